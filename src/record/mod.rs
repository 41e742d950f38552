//! Outputs of a realisation during its discharge: one recorder interface (`setup`,
//! `write`, `finish`) that the trajectory hasher, the velocity-profile accumulator and
//! the MCAP and VTK writers implement; and the SHA256SUMS of a run folder.

mod folder;
mod layout;
mod lock;
mod mcap;
mod profiles;
mod sums;
mod vtk;

pub use self::mcap::{
    speed_colour, McapRecorder, GRAINS_TOPIC, METADATA_NAME, REMAINING_TOPIC, STATE_SCHEMA,
    STATE_TOPIC, WALLS_TOPIC,
};
pub use folder::{
    check_real_dir, check_writable_name, create_new, file_sha256, link_in, make_dirs, read_at_most,
    read_file, read_named_regular_at_most, read_regular_at_most, read_text, temporary_name,
    write_atomic, MAX_FOLDER_FILE_BYTES,
};
pub use layout::{
    column_height, contrast, foxglove_layout, hex_colour, BACKGROUND, COLUMN_PACKING,
};
pub use lock::{lock_folder, lock_for_run, lock_path, remove_orphans, FolderLock};
pub use profiles::{Profiles, SLICES_D};
pub use sums::{
    bytes_sha256, is_inside, read_sums, verify_sums, verify_sums_with, write_sums, write_sums_of,
    SumsError, Verified,
};
pub use vtk::VtkRecorder;

use crate::engine::geometry::{Cell, Container};
use crate::engine::scene::Scene;
use crate::math::{Real, Vec3};
use sha2::{Digest, Sha256};
use std::io;

/// One frame of the discharge.
pub struct Frame<'a> {
    /// Time since the opening (s).
    pub time: Real,
    /// The scene at that time.
    pub scene: &'a Scene,
    /// Grains remaining above the lip.
    pub remaining: u32,
    /// Height of the lip (m).
    pub lip_z: Real,
}

/// The walls as a viewer draws them (one definition for the MCAP and VTK writers): the
/// cell's width, a drawing height for the plates, the gap, and the floor's (or the
/// hopper's walls') cross-section as polylines in the mid-plane (x, 0, z), left and right
/// of the outlet.
#[derive(Clone, Debug, PartialEq)]
pub struct WallOutline {
    /// Width in x (m).
    pub width: Real,
    /// Height the plates are drawn to (m).
    pub height: Real,
    /// Gap between the plates (m).
    pub gap: Real,
    /// The floor's cross-section, as polylines.
    pub strips: Vec<Vec<Vec3>>,
}

impl WallOutline {
    /// The outline of `cell`.
    pub fn of(cell: &Cell) -> WallOutline {
        let w = cell.width;
        let (half_d, tau, zeta) = (0.5 * cell.outlet, cell.bevel_run, cell.depth());
        let height = 0.25 * w.max(0.06);
        let p = |x: Real, z: Real| Vec3::new(x, 0.0, z);
        let strips = match cell.container {
            Container::Silo => vec![
                vec![
                    p(-0.5 * w, 0.0),
                    p(-half_d - tau, 0.0),
                    p(-half_d, -zeta),
                    p(-0.5 * w, -zeta),
                ],
                vec![
                    p(0.5 * w, 0.0),
                    p(half_d + tau, 0.0),
                    p(half_d, -zeta),
                    p(0.5 * w, -zeta),
                ],
            ],
            Container::Hopper => {
                let h = (0.5 * w - half_d) * crate::math::tan(crate::math::radians(cell.angle_deg));
                vec![
                    vec![p(-0.5 * w, height.max(h)), p(-0.5 * w, h), p(-half_d, 0.0)],
                    vec![p(0.5 * w, height.max(h)), p(0.5 * w, h), p(half_d, 0.0)],
                ]
            }
        };
        WallOutline {
            width: w,
            height,
            gap: cell.gap,
            strips,
        }
    }
}

/// Something that consumes the frames of a discharge.
pub trait Recorder {
    /// Called once, at the opening, before the first frame.
    fn setup(&mut self, cell: &Cell, scene: &Scene) -> io::Result<()>;
    /// Called for every frame, in time order.
    fn write(&mut self, frame: &Frame) -> io::Result<()>;
    /// Called once, after the last frame.
    fn finish(&mut self) -> io::Result<()>;
}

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
