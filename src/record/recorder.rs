//! The recorder that hashes a discharge's frames (the recorder interface is the
//! discharge's, [`crate::protocol::Recorder`]).

use crate::engine::geometry::Cell;
use crate::engine::scene::Scene;
use crate::protocol::{Frame, Recorder};
use sha2::{Digest, Sha256};
use std::io;

/// Hashes every frame's full state: SHA-256 over, per frame, the time (f64 LE), the
/// remaining count (u32 LE) and the scene's [`Scene::state_hash`]. Two runs with the
/// same trajectory hash went through the same states at every frame.
#[derive(Default)]
pub struct FrameHasher {
    hasher: Sha256,
    /// Frames seen.
    pub frames: u32,
    digest: Option<String>,
}

impl FrameHasher {
    /// The trajectory hash, once finished.
    pub fn digest(&self) -> Option<&str> {
        self.digest.as_deref()
    }
}

impl Recorder for FrameHasher {
    fn setup(&mut self, _: &Cell, _: &Scene) -> io::Result<()> {
        self.hasher.update(b"silo-frames-v1");
        Ok(())
    }
    fn write(&mut self, f: &Frame) -> io::Result<()> {
        self.hasher.update(f.time.to_le_bytes());
        self.hasher.update(f.remaining.to_le_bytes());
        self.hasher.update(f.scene.state_hash().as_bytes());
        self.frames += 1;
        Ok(())
    }
    fn finish(&mut self) -> io::Result<()> {
        let h = std::mem::take(&mut self.hasher);
        self.digest = Some(crate::engine::scene::hex(&h.finalize()));
        Ok(())
    }
}
