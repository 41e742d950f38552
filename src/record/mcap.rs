//! MCAP trajectories that open in Foxglove: grains as `foxglove.SceneUpdate` spheres
//! coloured by speed, the walls, the remaining count on its own channel, and every
//! grain's id, position and velocity as columns (`/grains/state`, schema
//! `silo.Grains`, for scripts and plot panels); a metadata record
//! (`silo.realisation`) says which realisation the file is.
//!
//! Frame: every entity is in the fixed frame `silo` (no transforms are published, so
//! Foxglove takes it as the root): metres, x across the cell, y across the gap between
//! the plates, z up, the origin at the centre of the outlet on the floor. The layout
//! `foxglove/silo-layout.json` frames a 3D panel on it.
//!
//! Byte-stable: JSON written by hand with fixed decimals, a fixed `library` string,
//! single-threaded zstd chunks, and log times derived from the simulated time, so the
//! same realisation always writes the same file.

use super::WallOutline;
use super::{Frame, Recorder};
use crate::engine::geometry::Cell;
use crate::engine::scene::Scene;
use crate::math::{Real, Vec3};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};

/// The `library` string written into every file's header.
pub const LIBRARY: &str = "silo-mcap-v1";

/// Channels of the file.
pub const GRAINS_TOPIC: &str = "/grains";
/// Walls, published once at t = 0.
pub const WALLS_TOPIC: &str = "/walls";
/// The remaining count, every frame.
pub const REMAINING_TOPIC: &str = "/remaining";
/// Every grain's id, position and velocity, every frame, as columns (`silo.Grains`).
pub const STATE_TOPIC: &str = "/grains/state";

/// Name of the metadata record that says which realisation a file is.
pub const METADATA_NAME: &str = "silo.realisation";

/// Speed (m/s) at the top of the colour scale.
pub const SPEED_SCALE: Real = 0.5;

const SCENE_UPDATE_SCHEMA: &str = r##"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array","items":{"type":"object"}},"entities":{"type":"array","items":{"$ref":"#/$defs/SceneEntity"}}},"$defs":{"Time":{"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"Vector3":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"Quaternion":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}},"Pose":{"type":"object","properties":{"position":{"$ref":"#/$defs/Vector3"},"orientation":{"$ref":"#/$defs/Quaternion"}}},"Color":{"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}},"SpherePrimitive":{"type":"object","properties":{"pose":{"$ref":"#/$defs/Pose"},"size":{"$ref":"#/$defs/Vector3"},"color":{"$ref":"#/$defs/Color"}}},"CubePrimitive":{"type":"object","properties":{"pose":{"$ref":"#/$defs/Pose"},"size":{"$ref":"#/$defs/Vector3"},"color":{"$ref":"#/$defs/Color"}}},"LinePrimitive":{"type":"object","properties":{"type":{"type":"integer"},"pose":{"$ref":"#/$defs/Pose"},"thickness":{"type":"number"},"scale_invariant":{"type":"boolean"},"points":{"type":"array","items":{"$ref":"#/$defs/Vector3"}},"color":{"$ref":"#/$defs/Color"},"colors":{"type":"array"},"indices":{"type":"array"}}},"SceneEntity":{"type":"object","properties":{"timestamp":{"$ref":"#/$defs/Time"},"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":{"$ref":"#/$defs/Time"},"frame_locked":{"type":"boolean"},"metadata":{"type":"array"},"arrows":{"type":"array"},"cubes":{"type":"array","items":{"$ref":"#/$defs/CubePrimitive"}},"spheres":{"type":"array","items":{"$ref":"#/$defs/SpherePrimitive"}},"cylinders":{"type":"array"},"lines":{"type":"array","items":{"$ref":"#/$defs/LinePrimitive"}},"triangles":{"type":"array"},"texts":{"type":"array"},"models":{"type":"array"}}}}}"##;

const REMAINING_SCHEMA: &str = r#"{"title":"silo.Remaining","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"t":{"type":"number","description":"time since the opening (s)"},"remaining":{"type":"integer","description":"grains above the lip"}}}"#;

/// Columns of equal length, one entry per grain in id order: what a script or a plot
/// panel reads (`/grains/state.vz[12]`), where the spheres carry only what is drawn.
pub const STATE_SCHEMA: &str = r#"{"title":"silo.Grains","type":"object","required":["timestamp","t","id","x","y","z","vx","vy","vz"],"additionalProperties":false,"properties":{"timestamp":{"type":"object","required":["sec","nsec"],"properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0}}},"t":{"type":"number","description":"time since the opening (s)"},"id":{"type":"array","items":{"type":"integer","minimum":0},"description":"grain id, fixed from the pour on"},"x":{"type":"array","items":{"type":"number"},"description":"position across the cell (m), 0 at the outlet's centre"},"y":{"type":"array","items":{"type":"number"},"description":"position between the plates (m)"},"z":{"type":"array","items":{"type":"number"},"description":"height above the floor (m)"},"vx":{"type":"array","items":{"type":"number"},"description":"velocity (m/s), to 10 µm/s"},"vy":{"type":"array","items":{"type":"number"},"description":"velocity (m/s), to 10 µm/s"},"vz":{"type":"array","items":{"type":"number"},"description":"velocity (m/s), to 10 µm/s"}}}"#;

/// Writes one realisation's trajectory to an MCAP file.
pub struct McapRecorder {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<mcap::Writer<BufWriter<std::fs::File>>>,
    grains: u16,
    walls: u16,
    remaining: u16,
    state: u16,
    seq: u32,
    buf: String,
    metadata: BTreeMap<String, String>,
    /// Frames written.
    pub frames: u32,
}

/// An MCAP error as an I/O error; an I/O error inside it (a full disk: "No space left
/// on device") is handed on as itself, with its kind, rather than as the crate's
/// "I/O error from writing, or reading a compression stream".
fn mcap_err(e: mcap::McapError) -> io::Error {
    match e {
        mcap::McapError::Io(e) => e,
        e => io::Error::other(e),
    }
}

fn time_ns(t: Real) -> u64 {
    (t * 1e9).round() as u64
}

fn stamp(out: &mut String, ns: u64) {
    let _ = write!(
        out,
        r#"{{"sec":{},"nsec":{}}}"#,
        ns / 1_000_000_000,
        ns % 1_000_000_000
    );
}

fn vec3(out: &mut String, v: Vec3) {
    let _ = write!(out, r#"{{"x":{:.6},"y":{:.6},"z":{:.6}}}"#, v.x, v.y, v.z);
}

const IDENTITY: &str = r#"{"x":0,"y":0,"z":0,"w":1}"#;

/// A viridis-like ramp: dark blue at rest, green, yellow at `SPEED_SCALE` and above.
pub fn speed_colour(speed: Real) -> [Real; 3] {
    const STOPS: [[Real; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.230, 0.322, 0.546],
        [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383],
        [0.993, 0.906, 0.144],
    ];
    let u = (speed / SPEED_SCALE).clamp(0.0, 1.0) * 4.0;
    let k = (u.floor() as usize).min(3);
    let f = u - k as Real;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    [
        a[0] + f * (b[0] - a[0]),
        a[1] + f * (b[1] - a[1]),
        a[2] + f * (b[2] - a[2]),
    ]
}

fn entity_open(out: &mut String, ns: u64, id: &str) {
    out.push_str(r#"{"deletions":[],"entities":[{"timestamp":"#);
    stamp(out, ns);
    let _ = write!(
        out,
        r#","frame_id":"silo","id":"{id}","lifetime":{{"sec":0,"nsec":0}},"frame_locked":false,"metadata":[],"arrows":[],"cylinders":[],"triangles":[],"texts":[],"models":[]"#
    );
}

impl McapRecorder {
    /// A recorder that will write `path` (through a temporary file renamed at finish).
    pub fn new(path: &Path) -> McapRecorder {
        McapRecorder {
            path: path.to_path_buf(),
            tmp: super::temporary_name(path),
            writer: None,
            grains: 0,
            walls: 0,
            remaining: 0,
            state: 0,
            seq: 0,
            buf: String::new(),
            metadata: BTreeMap::new(),
            frames: 0,
        }
    }

    /// The file's `silo.realisation` metadata record: what realisation it is (written
    /// at setup, before the first message; none when empty).
    pub fn with_metadata(mut self, metadata: BTreeMap<String, String>) -> McapRecorder {
        self.metadata = metadata;
        self
    }

    fn send(&mut self, channel: u16, ns: u64) -> io::Result<()> {
        let w = self.writer.as_mut().expect("setup first");
        self.seq += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.seq,
            log_time: ns,
            publish_time: ns,
        };
        w.write_to_known_channel(&header, self.buf.as_bytes())
            .map_err(mcap_err)
    }

    fn walls_message(&mut self, cell: &Cell) {
        let out = &mut self.buf;
        out.clear();
        entity_open(out, 0, "walls");
        let WallOutline {
            width: w,
            height,
            strips,
            ..
        } = WallOutline::of(cell);
        // The plates, as thin translucent boxes just outside the gap.
        out.push_str(r#","spheres":[],"cubes":["#);
        for (k, s) in [-1.0, 1.0].iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            out.push_str(r#"{"pose":{"position":"#);
            vec3(
                out,
                Vec3::new(0.0, s * (0.5 * cell.gap + 5e-5), 0.5 * height),
            );
            let _ = write!(out, r#","orientation":{IDENTITY}}},"size":"#);
            vec3(out, Vec3::new(w, 1e-4, height));
            out.push_str(r#","color":{"r":0.6,"g":0.7,"b":0.9,"a":0.15}}"#);
        }
        out.push_str(r#"],"lines":["#);
        for (k, strip) in strips.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            let _ = write!(
                out,
                r#"{{"type":0,"pose":{{"position":{{"x":0,"y":0,"z":0}},"orientation":{IDENTITY}}},"thickness":2,"scale_invariant":true,"points":["#
            );
            for (j, &q) in strip.iter().enumerate() {
                if j > 0 {
                    out.push(',');
                }
                vec3(out, q);
            }
            out.push_str(r#"],"color":{"r":0.8,"g":0.8,"b":0.8,"a":1},"colors":[],"indices":[]}"#);
        }
        out.push_str("]}]}");
    }

    /// The `silo.Grains` columns: positions to 1 µm, velocities to 10 µm/s (the sizes are
    /// the spheres').
    fn state_message(&mut self, f: &Frame, ns: u64) {
        let out = &mut self.buf;
        out.clear();
        out.push_str(r#"{"timestamp":"#);
        stamp(out, ns);
        let _ = write!(out, r#","t":{:.6}"#, f.time);
        let p = &f.scene.particles;
        let order = p.by_id();
        let column = |out: &mut String, name: &str, value: &dyn Fn(usize) -> String| {
            let _ = write!(out, r#","{name}":["#);
            for (k, &i) in order.iter().enumerate() {
                if k > 0 {
                    out.push(',');
                }
                out.push_str(&value(i as usize));
            }
            out.push(']');
        };
        column(out, "id", &|i| p.id[i].to_string());
        column(out, "x", &|i| format!("{:.6}", p.pos[i].x));
        column(out, "y", &|i| format!("{:.6}", p.pos[i].y));
        column(out, "z", &|i| format!("{:.6}", p.pos[i].z));
        column(out, "vx", &|i| format!("{:.5}", p.vel[i].x));
        column(out, "vy", &|i| format!("{:.5}", p.vel[i].y));
        column(out, "vz", &|i| format!("{:.5}", p.vel[i].z));
        out.push('}');
    }

    fn grains_message(&mut self, scene: &Scene, ns: u64) {
        let out = &mut self.buf;
        out.clear();
        entity_open(out, ns, "grains");
        out.push_str(r#","cubes":[],"lines":[],"spheres":["#);
        let p = &scene.particles;
        // In id order, whatever slots the grains sit in.
        for (k, i) in p.by_id().into_iter().enumerate() {
            let i = i as usize;
            if k > 0 {
                out.push(',');
            }
            out.push_str(r#"{"pose":{"position":"#);
            vec3(out, p.pos[i]);
            let _ = write!(out, r#","orientation":{IDENTITY}}},"size":"#);
            let d = 2.0 * p.radius[i];
            let _ = write!(out, r#"{{"x":{d:.6},"y":{d:.6},"z":{d:.6}}}"#);
            let [r, g, b] = speed_colour(p.vel[i].length());
            let _ = write!(
                out,
                r#","color":{{"r":{r:.3},"g":{g:.3},"b":{b:.3},"a":1}}}}"#
            );
        }
        out.push_str("]}]}");
    }
}

impl Recorder for McapRecorder {
    fn setup(&mut self, cell: &Cell, _: &Scene) -> io::Result<()> {
        // A new file, never opened through a link planted at the temporary name.
        let file = BufWriter::new(super::create_new(&self.tmp)?);
        let opts = mcap::WriteOptions::new()
            .library(LIBRARY)
            .profile("")
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(3)
            .compression_threads(0)
            .chunk_size(Some(4 << 20));
        let mut w = opts.create(file).map_err(mcap_err)?;
        if !self.metadata.is_empty() {
            w.write_metadata(&mcap::records::Metadata {
                name: METADATA_NAME.into(),
                metadata: self.metadata.clone(),
            })
            .map_err(mcap_err)?;
        }
        let scene_schema = w
            .add_schema(
                "foxglove.SceneUpdate",
                "jsonschema",
                SCENE_UPDATE_SCHEMA.as_bytes(),
            )
            .map_err(mcap_err)?;
        let rem_schema = w
            .add_schema("silo.Remaining", "jsonschema", REMAINING_SCHEMA.as_bytes())
            .map_err(mcap_err)?;
        let state_schema = w
            .add_schema("silo.Grains", "jsonschema", STATE_SCHEMA.as_bytes())
            .map_err(mcap_err)?;
        let meta = BTreeMap::new();
        self.grains = w
            .add_channel(scene_schema, GRAINS_TOPIC, "json", &meta)
            .map_err(mcap_err)?;
        self.walls = w
            .add_channel(scene_schema, WALLS_TOPIC, "json", &meta)
            .map_err(mcap_err)?;
        self.remaining = w
            .add_channel(rem_schema, REMAINING_TOPIC, "json", &meta)
            .map_err(mcap_err)?;
        self.state = w
            .add_channel(state_schema, STATE_TOPIC, "json", &meta)
            .map_err(mcap_err)?;
        self.writer = Some(w);
        self.walls_message(cell);
        self.send(self.walls, 0)
    }

    fn write(&mut self, f: &Frame) -> io::Result<()> {
        let ns = time_ns(f.time);
        self.grains_message(f.scene, ns);
        self.send(self.grains, ns)?;
        self.buf.clear();
        self.buf.push_str(r#"{"timestamp":"#);
        stamp(&mut self.buf, ns);
        let _ = write!(
            self.buf,
            r#","t":{:.6},"remaining":{}"#,
            f.time, f.remaining
        );
        // A clog's frame (the clogging protocol) says which clog, from 0; the record
        // holds its arch.
        if let Some(n) = f.clog {
            let _ = write!(self.buf, r#","clog":{n}"#);
        }
        self.buf.push('}');
        self.send(self.remaining, ns)?;
        self.state_message(f, ns);
        self.send(self.state, ns)?;
        self.frames += 1;
        Ok(())
    }

    fn finish(&mut self) -> io::Result<()> {
        if let Some(mut w) = self.writer.take() {
            w.finish().map_err(mcap_err)?;
            let file = w.into_inner();
            let file = file.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            drop(file);
            super::check_writable_name(&self.path)?;
            std::fs::rename(&self.tmp, &self.path)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A full disk during a trajectory write was reported as "I/O error from writing,
    /// or reading a compression stream" (issue #38).
    #[test]
    fn an_io_error_inside_the_mcap_crate_keeps_its_own_message() {
        let full = io::Error::from_raw_os_error(libc::ENOSPC);
        let e = mcap_err(mcap::McapError::Io(full));
        assert_eq!(e.kind(), io::ErrorKind::StorageFull);
        assert!(e.to_string().contains("No space left on device"), "{e}");
        let other = mcap_err(mcap::McapError::BadMagic);
        assert!(other.to_string().contains("Bad magic"), "{other}");
    }
}
