//! ParaView's path: a discharge as VTK XML PolyData, one `.vtp` per frame (every grain a
//! vertex with its id, radius, velocity and speed, in id order), the walls as polygons
//! in `walls.vtp`, and a `.pvd` collection that opens the frames as one time series,
//! the walls listed at every timestep (ParaView matches timesteps exactly, so a part
//! listed once shows only at that time). Frame k is at the round time k × the frame
//! interval (ParaView's time); the simulated time, a whole number of steps, is its
//! `simulated_time` field. ASCII, 17 significant digits: the values are the state's
//! bits, printed exactly.

use super::{Frame, Recorder, WallOutline};
use crate::engine::geometry::Cell;
use crate::engine::scene::Scene;
use crate::math::Real;
use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

/// Writes the frames of a discharge into a folder (see the module docs).
pub struct VtkRecorder {
    dir: PathBuf,
    /// (simulated time, file) of every frame written.
    frames: Vec<(Real, String)>,
    /// The frame interval (s): frame k is shown at k × it.
    interval: Option<Real>,
    buf: String,
}

/// A time as a short decimal: `t` to 9 decimals (nanoseconds), trailing zeros cut, so
/// that k × 0.01 reads `0.07`, not `0.07000000000000001`.
fn round_time(t: Real) -> String {
    let s = format!("{t:.9}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

impl VtkRecorder {
    /// A recorder writing into `dir` (created if missing).
    pub fn new(dir: &Path) -> VtkRecorder {
        VtkRecorder {
            dir: dir.to_path_buf(),
            frames: vec![],
            interval: None,
            buf: String::new(),
        }
    }

    /// The same, with frame k shown at the round time k × `interval` (s) in the `.pvd`
    /// and the frames' `TimeValue`.
    pub fn with_interval(mut self, interval: Real) -> VtkRecorder {
        self.interval = Some(interval);
        self
    }

    /// The time frame `k` is shown at: k × the interval, or its simulated time `t`.
    fn shown(&self, k: usize, t: Real) -> String {
        round_time(self.interval.map_or(t, |dt| k as Real * dt))
    }

    /// The frames written so far: (time since the opening, file name).
    pub fn frames(&self) -> &[(Real, String)] {
        &self.frames
    }

    fn put(&self, name: &str, text: &str) -> io::Result<()> {
        super::write_atomic(&self.dir.join(name), text.as_bytes())
    }
}

/// An ASCII data array of `n` components.
fn array<T: std::fmt::Display>(out: &mut String, ty: &str, name: &str, n: usize, v: &[T]) {
    let _ = write!(
        out,
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{n}\" format=\"ascii\">"
    );
    for (k, x) in v.iter().enumerate() {
        if k > 0 {
            out.push(' ');
        }
        let _ = write!(out, "{x}");
    }
    out.push_str("</DataArray>\n");
}

/// A float printed so that it reads back to the same bits (Rust's shortest round trip).
struct Exact(Real);

impl std::fmt::Display for Exact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

fn header(out: &mut String) {
    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n<PolyData>\n",
    );
}

impl Recorder for VtkRecorder {
    fn setup(&mut self, cell: &Cell, _: &Scene) -> io::Result<()> {
        std::fs::create_dir_all(&self.dir)?;
        // The walls: the two plates as rectangles at y = ±gap/2, the floor's (or the
        // hopper walls') cross-section extruded across the gap as quadrilaterals.
        let o = WallOutline::of(cell);
        let (hw, hy) = (0.5 * o.width, 0.5 * o.gap);
        let mut points: Vec<[Real; 3]> = vec![];
        let mut polys: Vec<Vec<usize>> = vec![];
        for y in [-hy, hy] {
            let base = points.len();
            points.extend([
                [-hw, y, 0.0],
                [hw, y, 0.0],
                [hw, y, o.height],
                [-hw, y, o.height],
            ]);
            polys.push((base..base + 4).collect());
        }
        for strip in &o.strips {
            for seg in strip.windows(2) {
                let base = points.len();
                let (a, b) = (seg[0], seg[1]);
                points.extend([
                    [a.x, -hy, a.z],
                    [b.x, -hy, b.z],
                    [b.x, hy, b.z],
                    [a.x, hy, a.z],
                ]);
                polys.push((base..base + 4).collect());
            }
        }
        let out = &mut self.buf;
        out.clear();
        header(out);
        let _ = writeln!(
            out,
            "<Piece NumberOfPoints=\"{}\" NumberOfPolys=\"{}\">",
            points.len(),
            polys.len()
        );
        out.push_str("<Points>\n");
        let flat: Vec<Exact> = points.iter().flatten().map(|&x| Exact(x)).collect();
        array(out, "Float64", "Points", 3, &flat);
        out.push_str("</Points>\n<Polys>\n");
        let conn: Vec<usize> = polys.iter().flatten().copied().collect();
        let offsets: Vec<usize> = polys
            .iter()
            .scan(0, |n, p| {
                *n += p.len();
                Some(*n)
            })
            .collect();
        array(out, "Int64", "connectivity", 1, &conn);
        array(out, "Int64", "offsets", 1, &offsets);
        out.push_str("</Polys>\n</Piece>\n</PolyData>\n</VTKFile>\n");
        let text = std::mem::take(&mut self.buf);
        self.put("walls.vtp", &text)?;
        self.buf = text;
        Ok(())
    }

    fn write(&mut self, frame: &Frame) -> io::Result<()> {
        let p = &frame.scene.particles;
        let order = p.by_id();
        let n = order.len();
        let out = &mut self.buf;
        out.clear();
        header(out);
        let shown = match self.interval {
            Some(dt) => round_time(self.frames.len() as Real * dt),
            None => format!("{:?}", frame.time),
        };
        let _ = writeln!(
            out,
            "<FieldData><DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" \
             format=\"ascii\">{shown}</DataArray><DataArray type=\"Float64\" \
             Name=\"simulated_time\" NumberOfTuples=\"1\" format=\"ascii\">{:?}</DataArray>\
             <DataArray type=\"Int64\" Name=\"remaining\" NumberOfTuples=\"1\" \
             format=\"ascii\">{}</DataArray></FieldData>",
            frame.time, frame.remaining
        );
        let _ = writeln!(out, "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\">");
        out.push_str("<PointData Scalars=\"radius\" Vectors=\"velocity\">\n");
        let ids: Vec<u32> = order.iter().map(|&i| p.id[i as usize]).collect();
        array(out, "UInt32", "id", 1, &ids);
        let radius: Vec<Exact> = order.iter().map(|&i| Exact(p.radius[i as usize])).collect();
        array(out, "Float64", "radius", 1, &radius);
        let vel: Vec<Exact> = order
            .iter()
            .flat_map(|&i| p.vel[i as usize].to_array())
            .map(Exact)
            .collect();
        array(out, "Float64", "velocity", 3, &vel);
        let speed: Vec<Exact> = order
            .iter()
            .map(|&i| Exact(p.vel[i as usize].length()))
            .collect();
        array(out, "Float64", "speed", 1, &speed);
        out.push_str("</PointData>\n<Points>\n");
        let pos: Vec<Exact> = order
            .iter()
            .flat_map(|&i| p.pos[i as usize].to_array())
            .map(Exact)
            .collect();
        array(out, "Float64", "Points", 3, &pos);
        out.push_str("</Points>\n<Verts>\n");
        let conn: Vec<usize> = (0..n).collect();
        let offsets: Vec<usize> = (1..=n).collect();
        array(out, "Int64", "connectivity", 1, &conn);
        array(out, "Int64", "offsets", 1, &offsets);
        out.push_str("</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n");
        let name = format!("grains_{:05}.vtp", self.frames.len());
        let text = std::mem::take(&mut self.buf);
        self.put(&name, &text)?;
        self.buf = text;
        self.frames.push((frame.time, name));
        Ok(())
    }

    fn finish(&mut self) -> io::Result<()> {
        let mut out = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
        );
        for (k, (t, name)) in self.frames.iter().enumerate() {
            let shown = self.shown(k, *t);
            let _ = writeln!(
                out,
                "<DataSet timestep=\"{shown}\" group=\"\" part=\"0\" file=\"{name}\"/>\n\
                 <DataSet timestep=\"{shown}\" group=\"\" part=\"1\" file=\"walls.vtp\"/>"
            );
        }
        out.push_str("</Collection>\n</VTKFile>\n");
        self.put("discharge.pvd", &out)
    }
}
