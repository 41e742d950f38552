//! Experiment manifests: the RON schema, versioned, validated into clear errors, and
//! expanded into the list of realisations of a tier.
//!
//! A manifest describes one experiment of the paper at its full size (the `paper`
//! values) and names its tiers; a tier may reduce realisations, angles, outlets or the
//! scene, and [`Plan::reductions`] lists every value a tier changed, for the report.
//! Lengths are in grain diameters d (fields ending in `_d`), angles in degrees, times
//! in seconds, energies in joules.

use crate::engine::geometry::{Cell, Container};
use crate::engine::material::Material;
use crate::math::Real;
use crate::protocol::Protocol;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod overrides;
mod reference;
pub use overrides::{Overrides, Tier, Variant};
pub use reference::{fields as reference_fields, reference};

/// The manifest version this engine reads.
pub const VERSION: u32 = 1;

/// An experiment manifest (`experiments/*.ron`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename = "Experiment")]
pub struct Manifest {
    /// Schema version; must be [`VERSION`].
    pub version: u32,
    /// Experiment name: the output folder's name.
    pub name: String,
    /// What the experiment is, in words (which figure of the paper).
    pub description: String,
    /// Master seed; each realisation's seed is derived from it.
    pub seed: u64,
    /// Grain diameter d (m).
    pub grain_diameter: Real,
    /// Material of grains and walls.
    pub material: Material,
    /// Cell sizes.
    pub cell: CellSpec,
    /// Protocol values (SPEC §6).
    pub protocol: ProtocolSpec,
    /// The systems: containers, outlet widths, angles, realisations.
    pub systems: Vec<SystemSpec>,
    /// Frames recorded during the discharge.
    pub frames: FrameSpec,
    /// Named tiers; `paper` must have no overrides; no name twice.
    #[serde(deserialize_with = "unique_keys")]
    pub tiers: BTreeMap<String, Tier>,
    /// Variants of the scene, each turning one knob away from the manifest's values
    /// (the speed–accuracy study); the manifest's own values are the reference, which
    /// is always run. Absent in the figure manifests.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variants: Vec<Variant>,
    /// Common random numbers for the manifest's own values too (see
    /// [`Variant::shared_packings`]); a variant that does not set it inherits it.
    #[serde(default)]
    pub shared_packings: bool,
}

/// Sizes of the cell, in grain diameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Width in x (d): periodic length of the silo, distance between hopper walls.
    pub width_d: Real,
    /// Gap between the plates (d).
    pub gap_d: Real,
    /// Horizontal run τ of the bevel (d).
    pub bevel_run_d: Real,
}

/// Protocol values of SPEC §6.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolSpec {
    /// Grains poured N.
    pub grains: i64,
    /// Time step as a fraction of the Rayleigh time.
    pub dt_fraction: Real,
    /// Neighbour skin (d).
    pub skin_d: Real,
    /// Overlap guard (d).
    pub max_overlap_d: Real,
    /// Kinetic-energy threshold of settling and jamming (J) for these grains; a tier or
    /// variant that changes the grains without setting it scales it alike (per grain).
    pub kinetic_energy: Real,
    /// 99th-percentile grain speed allowed when settled, after landing (m/s).
    pub settle_speed: Real,
    /// Settling ends after this long at most (s).
    pub settle_time_max: Real,
    /// Interval of the remaining count N(t) (s).
    pub record_interval: Real,
    /// Interval of the jam check (s).
    pub jam_interval: Real,
    /// Finished when fewer grains than this remain.
    pub end_count: i64,
    /// The discharge stops (timed out) after this long (s).
    pub discharge_time_max: Real,
    /// Grains are removed this far below the lip (d).
    pub removal_depth_d: Real,
}

impl ProtocolSpec {
    /// The protocol of one realisation in SI units: these values with `grains`
    /// poured, end count `end`, grain diameter `d` (m) and the pour's `seed`.
    pub fn in_si(&self, grains: usize, end: usize, d: Real, seed: u64) -> Protocol {
        Protocol {
            grains,
            diameter: d,
            seed,
            dt_fraction: self.dt_fraction,
            skin: self.skin_d * d,
            max_overlap: self.max_overlap_d * d,
            settle_energy: self.kinetic_energy,
            settle_speed: self.settle_speed,
            settle_time_max: self.settle_time_max,
            record_interval: self.record_interval,
            jam_interval: self.jam_interval,
            end_count: end,
            discharge_time_max: self.discharge_time_max,
            removal_depth: self.removal_depth_d * d,
            stop_at_window: false,
        }
    }
}

/// One container with its outlets and angles; every (outlet, angle) is a system.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// `silo` or `hopper`.
    pub container: Container,
    /// Outlet widths D (d).
    pub outlets_d: Vec<Real>,
    /// Bevel or hopper angles α (degrees).
    pub angles_deg: Vec<Real>,
    /// Realisations per system.
    pub realisations: i64,
}

/// What is recorded during the discharge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameSpec {
    /// Interval between frames (s).
    pub interval: Real,
    /// Frames recorded from the opening.
    pub count: i64,
    /// Frames discarded at the start of the velocity profiles.
    pub skip: i64,
    /// The first this many replicas of each system accumulate velocity profiles.
    pub profile_realisations: i64,
    /// The first this many replicas of each system write an MCAP trajectory.
    pub mcap_realisations: i64,
    /// Where in the discharge the velocity profiles are taken, as fractions of the
    /// grains that leave before the end count: `(0.2, 0.8)` takes the frames between the
    /// 20% and 80% points, the window of the rate fit (while the column is tall and the
    /// flow steady). Absent: every frame after `skip`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile_window: Option<(Real, Real)>,
}

/// A manifest that cannot be used; the message names the file, the place and the
/// allowed range.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The manifest's path.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// RON syntax error, unknown or missing field, wrong type.
    #[error("{file}:{line}:{col}: {message}")]
    Parse {
        /// The manifest's path.
        file: PathBuf,
        /// Line (1-based).
        line: usize,
        /// Column (1-based).
        col: usize,
        /// RON's message.
        message: String,
    },
    /// A value outside its allowed range.
    #[error("{file}: {field} = {value} is out of range: {range}")]
    Value {
        /// The manifest's path.
        file: PathBuf,
        /// The field, as a path (`systems[0].outlets_d[1]`).
        field: String,
        /// The value given.
        value: String,
        /// The allowed range.
        range: String,
    },
    /// The tier asked for does not exist.
    #[error("{file}: tier `{tier}` does not exist; the manifest has: {available}")]
    NoTier {
        /// The manifest's path.
        file: PathBuf,
        /// The tier asked for.
        tier: String,
        /// The tiers it has.
        available: String,
    },
}

/// One realisation of a tier, fully specified.
#[derive(Clone, Debug, PartialEq)]
pub struct RealisationSpec {
    /// Index in the tier's list (what `--only` selects).
    pub index: usize,
    /// Silo or hopper.
    pub container: Container,
    /// Outlet width D (d).
    pub outlet_d: Real,
    /// Angle α (degrees).
    pub angle_deg: Real,
    /// Replica number within the system.
    pub replica: u32,
    /// The cell.
    pub cell: Cell,
    /// The protocol, with its derived seed.
    pub protocol: Protocol,
    /// Whether to accumulate velocity profiles.
    pub profiles: bool,
    /// Whether to write an MCAP trajectory.
    pub mcap: bool,
    /// The material (a variant may soften it).
    pub material: Material,
    /// The variant's name; None for the reference.
    pub variant: Option<String>,
    /// For a paired variant ([`Variant::paired`]): the packing it starts from, the
    /// reference replica's (same system, same replica) instead of settling its own.
    pub start: Option<Box<Packing>>,
}

/// What a settled packing is a pure function of: the pour and settling run in `cell`
/// with its lid closed, at `material`, with `protocol`'s grains, seed, time step and
/// settling criteria.
#[derive(Clone, Debug, PartialEq)]
pub struct Packing {
    /// The cell (its lid closed for the pour).
    pub cell: Cell,
    /// The material the grains settle at.
    pub material: Material,
    /// The protocol of the pour and settling.
    pub protocol: Protocol,
}

/// The file-name stem of a realisation (see [`RealisationSpec::stem`]).
pub fn stem(
    variant: Option<&str>,
    container: Container,
    outlet_d: Real,
    angle_deg: Real,
    replica: u32,
) -> String {
    let c = match container {
        Container::Silo => "silo",
        Container::Hopper => "hopper",
    };
    let v = variant.map_or(String::new(), |v| format!("{v}-"));
    format!("{v}{c}-D{outlet_d}-a{angle_deg}-r{replica:03}")
}

impl RealisationSpec {
    /// A file-name stem naming the realisation, e.g. `silo-D5.5-a45-r003`, prefixed
    /// by its variant's name (`dt0.2-silo-D5.5-a45-r003`).
    pub fn stem(&self) -> String {
        stem(
            self.variant.as_deref(),
            self.container,
            self.outlet_d,
            self.angle_deg,
            self.replica,
        )
    }

    /// The packing it discharges from: its paired reference's ([`Self::start`]), or the
    /// one it settles itself.
    pub fn packing(&self) -> Packing {
        match &self.start {
            Some(p) => (**p).clone(),
            None => Packing {
                cell: self.cell.clone(),
                material: self.material,
                protocol: self.protocol.clone(),
            },
        }
    }
}

/// A tier expanded: what to run and how it differs from the paper.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The tier's name.
    pub tier: String,
    /// Every realisation, in index order.
    pub realisations: Vec<RealisationSpec>,
    /// "field: paper value → tier value" for every value the tier changed.
    pub reductions: Vec<String>,
    /// Frames recorded during the discharge, interval and skip.
    pub frames: FrameSpec,
    /// SHA-256 of the manifest file's bytes.
    pub manifest_sha256: String,
}

/// A manifest with the path and bytes it was read from.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The parsed, validated manifest.
    pub manifest: Manifest,
    /// Its path.
    pub path: PathBuf,
    /// Its bytes as read (a tier folder's `manifest.ron` is these, not the file read
    /// again: it may have been edited since, or be a pipe).
    pub bytes: Vec<u8>,
}

/// The most bytes a manifest may have (the project's largest is under 10 KiB): the read
/// stops there, so a device named as a manifest (`/dev/zero`) cannot make it run forever.
pub const MAX_MANIFEST_BYTES: u64 = 1 << 20;

/// A value as an error shows it: a number longer than 24 characters (Rust writes 1e300
/// as 301 digits) in exponent form, `1e300`; anything else as it is.
fn shown(value: &dyn std::fmt::Display) -> String {
    let text = value.to_string();
    match text.parse::<f64>() {
        Ok(x) if text.len() > 24 => format!("{x:e}"),
        _ => text,
    }
}

/// Reads (at most [`MAX_MANIFEST_BYTES`]; a pipe is read like a file), parses and
/// validates a manifest named on the command line.
pub fn load(path: &Path) -> Result<Loaded, ManifestError> {
    load_bytes(path, crate::folder::read_at_most(path, MAX_MANIFEST_BYTES))
}

/// [`load`] for the `manifest.ron` a results folder holds: only a regular file is read
/// (not a link, a pipe or a device, whose open or read could block for ever; see
/// [`crate::record::read_file`]), at most [`MAX_MANIFEST_BYTES`].
pub fn load_from_folder(path: &Path) -> Result<Loaded, ManifestError> {
    load_bytes(
        path,
        crate::folder::read_regular_at_most(path, MAX_MANIFEST_BYTES),
    )
}

/// [`load`] for a manifest that a results folder names (`slurm/campaign.json`): a link
/// is followed, but only a regular file is read (see
/// [`crate::record::read_named_regular_at_most`]), so a pipe cannot block the reader.
pub fn load_named(path: &Path) -> Result<Loaded, ManifestError> {
    load_bytes(
        path,
        crate::folder::read_named_regular_at_most(path, MAX_MANIFEST_BYTES),
    )
}

fn load_bytes(path: &Path, bytes: std::io::Result<Vec<u8>>) -> Result<Loaded, ManifestError> {
    let io = |source| ManifestError::Io {
        file: path.to_path_buf(),
        source,
    };
    let bytes = bytes.map_err(io)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?;
    let manifest = parse(text, path)?;
    Ok(Loaded {
        manifest,
        path: path.to_path_buf(),
        bytes,
    })
}

/// Parses and validates manifest text; `path` names it in errors.
pub fn parse(text: &str, path: &Path) -> Result<Manifest, ManifestError> {
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    // A byte-order mark, as some editors write, is not RON: read past it.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let m: Manifest = options.from_str(text).map_err(|e| {
        let (line, col) = (e.span.start.line, e.span.start.col);
        let mut message = e.code.to_string();
        // RON reads `6000.0` for an integer field as 6000 followed by a stray `.`.
        let here: Vec<char> = text
            .lines()
            .nth(line.saturating_sub(1))
            .unwrap_or("")
            .chars()
            .collect();
        let at = col.saturating_sub(1);
        if here.get(at) == Some(&'.') && at > 0 && here[at - 1].is_ascii_digit() {
            message =
                format!("{message}: this field is an integer; write it without a decimal point");
        }
        ManifestError::Parse {
            file: path.to_path_buf(),
            line,
            col,
            message,
        }
    })?;
    validate(&m, path)?;
    Ok(m)
}

/// What a name that becomes a path or a shell word may be: [`is_word`].
pub const WORD: &str = "a word of ASCII letters, digits, '.', '_' and '-' that starts with a \
                        letter or digit (it becomes a folder name)";

/// Whether `s` matches `[A-Za-z0-9][A-Za-z0-9._-]*` (at most 64 characters): safe as
/// a file name and as a shell word, never `.`, `..` or a path.
pub fn is_word(s: &str) -> bool {
    let mut c = s.chars();
    s.len() <= 64
        && c.next().is_some_and(|c| c.is_ascii_alphanumeric())
        && c.all(|c| c.is_ascii_alphanumeric() || "._-".contains(c))
}

/// A real as the manifest would write it: plain when short, else in e-notation.
fn num(x: Real) -> String {
    let plain = x.to_string();
    if plain.len() <= 12 {
        plain
    } else {
        format!("{x:e}")
    }
}

/// Most grains in one realisation (memory: about 1 kB a grain with its lists).
pub const MAX_GRAINS: i64 = 1_000_000;
/// Most realisations a tier may plan (memory of the plan, and the folder's size).
pub const MAX_REALISATIONS: u128 = 1_000_000;
/// Most grain-steps one realisation may cost, estimated as grains × (longest
/// settling plus longest discharge) / Δt: 1e12 is about 14 hours of one core at 20 M
/// grain-steps/s (the paper's realisation is at most 1.4e11).
pub const MAX_GRAIN_STEPS: Real = 1e12;

/// The documented range of every real-valued field: (field, low, high, low included).
/// Lengths in d, times in s, energies in J, speeds in m/s.
const RANGES: [(&str, Real, Real, bool, &str); 17] = [
    ("grain_diameter", 1e-5, 0.1, true, " m"),
    ("material.density", 100.0, 1e5, true, " kg/m³"),
    ("material.young", 1e4, 1e12, true, " Pa"),
    ("cell.width_d", 0.0, 1e4, false, " d"),
    ("cell.gap_d", 1.0, 4.0, false, " d"),
    ("cell.bevel_run_d", 0.0, 10.0, true, " d"),
    ("dt_fraction", 1e-3, 1.0, true, " Rayleigh times"),
    ("skin_d", 0.0, 2.0, false, " d"),
    ("max_overlap_d", 0.0, 0.5, false, " d"),
    ("kinetic_energy", 0.0, 1e3, false, " J"),
    ("settle_speed", 0.0, 10.0, false, " m/s"),
    ("settle_time_max", 0.0, 100.0, false, " s"),
    ("record_interval", 1e-4, 100.0, true, " s"),
    ("jam_interval", 1e-4, 100.0, true, " s"),
    ("discharge_time_max", 0.0, 1000.0, false, " s"),
    ("removal_depth_d", 0.0, 100.0, false, " d"),
    ("frames.interval", 1e-4, 100.0, true, " s"),
];

/// Whether `x` lies in the documented range of the real field `field` (its last path
/// component looked up in the table; a field the table lacks has no range), else the
/// range as words, e.g. `(0, 2] d`. The command line checks its options against the
/// same table: `--skin` is a manifest's `skin_d`, `--dt-fraction` its `dt_fraction`.
///
/// ```
/// use silo::manifest::in_range;
/// assert!(in_range("protocol.skin_d", 0.2).is_ok());
/// assert_eq!(in_range("skin_d", f64::NAN).unwrap_err(), "(0, 2] d");
/// ```
pub fn in_range(field: &str, x: Real) -> Result<(), String> {
    let key = field.rsplit('.').next().unwrap_or(field);
    let key = if field.ends_with("frames.interval") {
        "frames.interval"
    } else {
        key
    };
    let Some(&(_, lo, hi, closed, unit)) = RANGES
        .iter()
        .find(|(f, ..)| *f == key || f.rsplit('.').next() == Some(key))
    else {
        return Ok(());
    };
    let ok = x.is_finite() && (if closed { x >= lo } else { x > lo }) && x <= hi;
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{}{lo}, {hi}]{unit}",
            if closed { "[" } else { "(" }
        ))
    }
}

/// A realisation's estimated cost in grain-steps: grains × (longest settling +
/// longest discharge) / Δt.
pub fn estimated_grain_steps(protocol: &Protocol, material: &Material) -> Real {
    let p = protocol;
    p.grain_steps(material, p.settle_time_max + p.discharge_time_max)
}

/// Reads a `BTreeMap` and refuses a key given twice (RON's maps keep the last).
fn unique_keys<'de, D, V>(d: D) -> Result<BTreeMap<String, V>, D::Error>
where
    D: serde::Deserializer<'de>,
    V: Deserialize<'de>,
{
    struct Visit<V>(std::marker::PhantomData<V>);
    impl<'de, V: Deserialize<'de>> serde::de::Visitor<'de> for Visit<V> {
        type Value = BTreeMap<String, V>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a map of tiers with distinct names")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(
            self,
            mut a: A,
        ) -> Result<Self::Value, A::Error> {
            let mut out = BTreeMap::new();
            while let Some((k, v)) = a.next_entry::<String, V>()? {
                if out.contains_key(&k) {
                    return Err(serde::de::Error::custom(format!(
                        "tier `{k}` is given twice"
                    )));
                }
                out.insert(k, v);
            }
            Ok(out)
        }
    }
    d.deserialize_map(Visit(std::marker::PhantomData))
}

fn validate(m: &Manifest, path: &Path) -> Result<(), ManifestError> {
    let ck = Check { path };
    check_names(m, &ck)?;
    check_material(m, &ck)?;
    check_cell(m, &ck)?;
    check_protocol(m, &ck)?;
    check_systems(m, &ck)?;
    check_frames(m, &ck)?;
    check_tiers(m, &ck)?;
    check_variants(m, &ck)?;
    check_plans(m, &ck)
}

/// Where a check's error points: the manifest's file.
struct Check<'a> {
    path: &'a Path,
}

impl Check<'_> {
    /// `field = value` is outside `range`.
    fn bad(
        &self,
        field: &str,
        value: &dyn std::fmt::Display,
        range: &str,
    ) -> Result<(), ManifestError> {
        Err(ManifestError::Value {
            file: self.path.to_path_buf(),
            field: field.to_string(),
            value: shown(value),
            range: range.to_string(),
        })
    }

    /// `field`'s value `x` is in its [`RANGES`] entry.
    fn range(&self, field: &str, x: Real) -> Result<(), ManifestError> {
        match in_range(field, x) {
            Ok(()) => Ok(()),
            Err(r) => self.bad(field, &num(x), &r),
        }
    }
}

/// The format version and the names that become paths: the experiment's and the tiers'.
fn check_names(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    if m.version != VERSION {
        return ck.bad(
            "version",
            &m.version,
            &format!("this engine reads version {VERSION}"),
        );
    }
    if !is_word(&m.name) {
        return ck.bad("name", &format!("{:?}", m.name), WORD);
    }
    for name in m.tiers.keys() {
        if !is_word(name) {
            return ck.bad(&format!("tiers.{name:?}"), &format!("{name:?}"), WORD);
        }
    }
    Ok(())
}

/// The grain diameter and the material (SPEC §3).
fn check_material(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    ck.range("grain_diameter", m.grain_diameter)?;
    if let Err(e) = m.material.validate() {
        let (field, range) = e.split_once(" must be ").unwrap_or(("material", &e));
        let value = match field {
            "density" => m.material.density,
            "young" => m.material.young,
            "poisson" => m.material.poisson,
            "restitution" => m.material.restitution,
            _ => m.material.friction,
        };
        return ck.bad(&format!("material.{field}"), &value, range);
    }
    ck.range("material.density", m.material.density)?;
    ck.range("material.young", m.material.young)?;
    if m.material.friction > 10.0 {
        return ck.bad("material.friction", &m.material.friction, "[0, 10]");
    }
    Ok(())
}

/// The cell's sizes.
fn check_cell(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let c = &m.cell;
    if !(c.gap_d > 1.0 && c.gap_d <= 4.0) {
        return ck.bad(
            "cell.gap_d",
            &c.gap_d,
            "(1, 4] (wider than a grain, at most a few grains: quasi-2D)",
        );
    }
    ck.range("cell.bevel_run_d", c.bevel_run_d)?;
    ck.range("cell.width_d", c.width_d)?;
    Ok(())
}

/// The protocol's counts and values, and the frames' counts.
fn check_protocol(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let p = &m.protocol;
    let counts = [
        ("protocol.grains", p.grains, 1, MAX_GRAINS),
        ("protocol.end_count", p.end_count, 1, MAX_GRAINS),
        ("frames.count", m.frames.count, 0, 100_000),
        ("frames.skip", m.frames.skip, 0, 100_000),
        (
            "frames.profile_realisations",
            m.frames.profile_realisations,
            0,
            100_000,
        ),
        (
            "frames.mcap_realisations",
            m.frames.mcap_realisations,
            0,
            100_000,
        ),
    ];
    for (field, v, min, max) in counts {
        if v < min || v > max {
            return ck.bad(field, &v, &format!("an integer in [{min}, {max}]"));
        }
    }
    ck.range("protocol.dt_fraction", p.dt_fraction)?;
    if let Some((lo, hi)) = m.frames.profile_window {
        if !((0.0..1.0).contains(&lo) && lo < hi && hi <= 1.0) {
            return ck.bad(
                "frames.profile_window",
                &format!("({lo}, {hi})"),
                "(lo, hi) with 0 <= lo < hi <= 1 (fractions of the discharge)",
            );
        }
    }
    for (f, v) in [
        ("protocol.skin_d", p.skin_d),
        ("protocol.max_overlap_d", p.max_overlap_d),
        ("protocol.kinetic_energy", p.kinetic_energy),
        ("protocol.settle_speed", p.settle_speed),
        ("protocol.settle_time_max", p.settle_time_max),
        ("protocol.record_interval", p.record_interval),
        ("protocol.jam_interval", p.jam_interval),
        ("protocol.discharge_time_max", p.discharge_time_max),
        ("protocol.removal_depth_d", p.removal_depth_d),
        ("frames.interval", m.frames.interval),
    ] {
        ck.range(f, v)?;
    }
    if p.end_count >= p.grains {
        return ck.bad(
            "protocol.end_count",
            &p.end_count,
            &format!("< protocol.grains = {}", p.grains),
        );
    }
    Ok(())
}

/// The systems: outlets and angles, each outlet fitting every tier's width.
fn check_systems(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let c = &m.cell;
    if m.systems.is_empty() {
        return ck.bad("systems", &"[]", "at least one system");
    }
    for (k, s) in m.systems.iter().enumerate() {
        if s.realisations < 1 || s.realisations > 100_000 {
            return ck.bad(
                &format!("systems[{k}].realisations"),
                &s.realisations,
                "an integer in [1, 100000]",
            );
        }
        for (x, list) in [("outlets_d", &s.outlets_d), ("angles_deg", &s.angles_deg)] {
            if let Some(j) = (1..list.len()).find(|&j| list[..j].contains(&list[j])) {
                return ck.bad(
                    &format!("systems[{k}].{x}[{j}]"),
                    &list[j],
                    "a value not already in the list",
                );
            }
        }
        if s.outlets_d.is_empty() || s.angles_deg.is_empty() {
            return ck.bad(
                &format!("systems[{k}]"),
                &"no outlets or no angles",
                "at least one of each",
            );
        }
        for (j, &d) in s.outlets_d.iter().enumerate() {
            if !(d > 1.0 && d.is_finite()) {
                return ck.bad(&format!("systems[{k}].outlets_d[{j}]"), &d, "> 1 (D > d)");
            }
            let min_w = d + 2.0 * c.bevel_run_d + 4.0;
            for (f, w) in [("cell.width_d", c.width_d)].into_iter().chain(
                m.tiers
                    .iter()
                    .filter_map(|(n, t)| t.set.width_d.map(|w| (n.as_str(), w))),
            ) {
                if !(w >= min_w && w.is_finite()) {
                    let field = if f == "cell.width_d" {
                        f.to_string()
                    } else {
                        format!("tiers.{f}.width_d")
                    };
                    return ck.bad(&field, &w, &format!(">= D + 2τ + 4 = {min_w} for D = {d}"));
                }
            }
        }
        for (j, &a) in s.angles_deg.iter().enumerate() {
            if !(0.0..90.0).contains(&a) {
                return ck.bad(
                    &format!("systems[{k}].angles_deg[{j}]"),
                    &a,
                    "[0, 90) degrees",
                );
            }
        }
    }
    Ok(())
}

/// The frames skipped, at most those recorded.
fn check_frames(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    if m.frames.skip > m.frames.count {
        return ck.bad(
            "frames.skip",
            &m.frames.skip,
            &format!("<= frames.count = {}", m.frames.count),
        );
    }
    Ok(())
}

/// The tiers: the paper tier overrides nothing; each override in range; subsets of the systems' values; variants by name.
fn check_tiers(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let names: Vec<&str> = m.variants.iter().map(|v| v.name.as_str()).collect();
    match m.tiers.get("paper") {
        None => {
            return ck.bad(
                "tiers",
                &"no `paper` tier",
                "a `paper` tier (the paper's counts) must exist",
            )
        }
        Some(t)
            if *t
                != Tier {
                    description: t.description.clone(),
                    ..Tier::default()
                } =>
        {
            return ck.bad(
                "tiers.paper",
                &"overrides",
                "the paper tier overrides nothing",
            );
        }
        _ => {}
    }
    for (name, t) in &m.tiers {
        let f = |x: &str| format!("tiers.{name}.{x}");
        for (x, v, min, max) in [
            ("realisations", t.realisations, 1, 100_000),
            ("frames", t.frames, 0, 100_000),
            ("frames_skip", t.frames_skip, 0, 100_000),
            ("profile_realisations", t.profile_realisations, 0, 100_000),
            ("mcap_realisations", t.mcap_realisations, 0, 100_000),
        ] {
            if let Some(v) = v {
                if v < min || v > max {
                    return ck.bad(&f(x), &v, &format!("an integer in [{min}, {max}]"));
                }
            }
        }
        check_overrides(&t.set, &format!("tiers.{name}"), ck)?;
        let (tp, _) = m.values(t, None);
        if tp.end_count >= tp.grains {
            return ck.bad(
                &f("end_count"),
                &tp.end_count,
                &format!("< grains = {}", tp.grains),
            );
        }
        let all_outlets: Vec<Real> = m.systems.iter().flat_map(|s| s.outlets_d.clone()).collect();
        let all_angles: Vec<Real> = m
            .systems
            .iter()
            .flat_map(|s| s.angles_deg.clone())
            .collect();
        for (x, sub, all) in [
            ("outlets_d", &t.outlets_d, &all_outlets),
            ("angles_deg", &t.angles_deg, &all_angles),
        ] {
            if let Some(sub) = sub {
                for (j, v) in sub.iter().enumerate() {
                    if sub[..j].contains(v) {
                        return ck.bad(
                            &format!("tiers.{name}.{x}[{j}]"),
                            v,
                            "a value not already in the list",
                        );
                    }
                    if !all.contains(v) {
                        return ck.bad(
                            &format!("tiers.{name}.{x}[{j}]"),
                            v,
                            "one of the systems' values",
                        );
                    }
                }
            }
        }
        let count = t.frames.unwrap_or(m.frames.count);
        let skip = t.frames_skip.unwrap_or(m.frames.skip);
        if skip > count {
            return ck.bad(&f("frames_skip"), &skip, &format!("<= frames = {count}"));
        }
    }
    for (name, t) in &m.tiers {
        let sel = t.variants.as_deref().unwrap_or_default();
        for (j, v) in sel.iter().enumerate() {
            if sel[..j].contains(v) {
                return ck.bad(
                    &format!("tiers.{name}.variants[{j}]"),
                    &format!("{v:?}"),
                    "a variant not already in the list",
                );
            }
            if !names.contains(&v.as_str()) {
                return ck.bad(
                    &format!("tiers.{name}.variants[{j}]"),
                    &format!("{v:?}"),
                    "one of the variants' names",
                );
            }
        }
    }
    Ok(())
}

/// The variants: names, systems, overrides and factors that leave a usable scene in every tier.
fn check_variants(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    let c = &m.cell;
    let names: Vec<&str> = m.variants.iter().map(|v| v.name.as_str()).collect();
    for (i, v) in m.variants.iter().enumerate() {
        let f = |x: &str| format!("variants[{i}].{x}");
        if !is_word(&v.name) {
            return ck.bad(&f("name"), &format!("{:?}", v.name), WORD);
        }
        if names[..i].contains(&v.name.as_str()) {
            return ck.bad(
                &f("name"),
                &format!("{:?}", v.name),
                "a name no other variant has",
            );
        }
        if v.knob.is_empty() {
            return ck.bad(&f("knob"), &"\"\"", "the knob's name, not empty");
        }
        for (j, &k) in v.systems.iter().flatten().enumerate() {
            if k >= m.systems.len() {
                return ck.bad(
                    &format!("variants[{i}].systems[{j}]"),
                    &k,
                    &format!("a system index in [0, {}]", m.systems.len() - 1),
                );
            }
        }
        if let Some(r) = v.realisations {
            if !(1..=100_000).contains(&r) {
                return ck.bad(&f("realisations"), &r, "an integer in [1, 100000]");
            }
        }
        if let Some(list) = &v.systems {
            if let Some(j) = (1..list.len()).find(|&j| list[..j].contains(&list[j])) {
                return ck.bad(
                    &format!("variants[{i}].systems[{j}]"),
                    &list[j],
                    "a system not already in the list",
                );
            }
        }
        check_overrides(&v.set, &format!("variants[{i}]"), ck)?;
        if v.paired == Some(true) {
            // What the pour and settling depend on stays the reference's.
            let real = |x: Option<Real>| x.map(|v| v.to_string());
            let int = |x: Option<i64>| x.map(|v| v.to_string());
            let scene = [
                ("grains_factor", real(v.grains_factor)),
                ("width_factor", real(v.width_factor)),
                ("shared_packings", v.shared_packings.map(|b| b.to_string())),
                ("grains", int(v.set.grains)),
                ("end_count", int(v.set.end_count)),
                ("width_d", real(v.set.width_d)),
                ("kinetic_energy", real(v.set.kinetic_energy)),
                ("settle_speed", real(v.set.settle_speed)),
                ("settle_time_max", real(v.set.settle_time_max)),
            ];
            if let Some((x, Some(value))) = scene.iter().find(|(_, set)| set.is_some()) {
                return ck.bad(
                    &f(x),
                    value,
                    "absent in a paired variant: it starts from the reference's packing, so it \
                     keeps the scene, the grains and the settling (pairing changes only the \
                     discharge: time step, Young's modulus, skin, removal depth, when it stops)",
                );
            }
        }
        for (x, val) in [
            ("young_factor", v.young_factor),
            ("grains_factor", v.grains_factor),
            ("width_factor", v.width_factor),
        ] {
            if let Some(val) = val {
                if !(val.is_finite() && (1e-3..=1e3).contains(&val)) {
                    return ck.bad(&f(x), &val, "[0.001, 1000]");
                }
            }
        }
        if let Some(wf) = v.width_factor {
            for (name, t) in &m.tiers {
                // The widest outlet this variant runs in this tier, if it runs.
                let runs = t.variants.as_ref().is_none_or(|sel| sel.contains(&v.name));
                let widest = m
                    .systems
                    .iter()
                    .enumerate()
                    .filter_map(|(k, s)| selection(t, Some(v), k, s))
                    .flat_map(|(outlets, _, _)| outlets)
                    .fold(Real::NAN, Real::max);
                if !runs || widest.is_nan() {
                    continue;
                }
                let min_w = widest + 2.0 * c.bevel_run_d + 4.0;
                let w = m.values(t, Some(v)).1.width_d * wf;
                if w < min_w {
                    return ck.bad(
                        &f("width_factor"),
                        &wf,
                        &format!(
                            "a factor that leaves the width >= D + 2τ + 4 = {min_w} d in tier \
                             `{name}` (here {w} d)"
                        ),
                    );
                }
            }
        }
        for (name, t) in &m.tiers {
            let scale = v.grains_factor.unwrap_or(1.0) * v.width_factor.unwrap_or(1.0);
            let (vp, _) = m.values(t, Some(v));
            let grains = (vp.grains as Real * scale).round();
            let end = (vp.end_count as Real * scale).round();
            if (v.grains_factor, v.width_factor) == (None, None) && end >= grains {
                return ck.bad(
                    &f(if v.set.grains.is_some() {
                        "grains"
                    } else {
                        "end_count"
                    }),
                    &format!("{grains} grains, end count {end}"),
                    &format!("an end count below the grains in tier `{name}`"),
                );
            }
            if grains < 1.0 || end >= grains || end < 1.0 {
                let field = match (v.grains_factor, v.width_factor) {
                    (Some(_), None) => f("grains_factor"),
                    (None, Some(_)) => f("width_factor"),
                    _ => format!("variants[{i}].grains_factor × width_factor"),
                };
                return ck.bad(
                    &field,
                    &scale,
                    &format!(
                        "a factor that leaves an end count of at least 1 and below the grains \
                         in tier `{name}` (here {grains} grains, end count {end})"
                    ),
                );
            }
        }
    }
    Ok(())
}

/// The values `set` gives, each in its range: counts in [1, [`MAX_GRAINS`]], reals in
/// [`RANGES`]; `at` names the section (`tiers.quick`, `variants[2]`).
fn check_overrides(set: &Overrides, at: &str, ck: &Check<'_>) -> Result<(), ManifestError> {
    for (x, v) in set.integers() {
        if !(1..=MAX_GRAINS).contains(&v) {
            return ck.bad(
                &format!("{at}.{x}"),
                &v,
                &format!("an integer in [1, {MAX_GRAINS}]"),
            );
        }
    }
    for (x, v) in set.reals() {
        ck.range(&format!("{at}.{x}"), v)?;
    }
    Ok(())
}

/// Every tier planned: bounded first (counted without building), then expanded, so that each realisation's derived values and cost are checked before any run.
fn check_plans(m: &Manifest, ck: &Check<'_>) -> Result<(), ManifestError> {
    // Every tier planned: bounded first (counted without building), then expanded,
    // so that each realisation's derived values and cost are checked before any run.
    for (name, t) in &m.tiers {
        let count = planned_count(m, t);
        if count > MAX_REALISATIONS {
            return ck.bad(
                &format!("tiers.{name}"),
                &format!("{count} realisations"),
                &format!("at most {MAX_REALISATIONS} realisations a tier"),
            );
        }
        if count == 0 {
            return ck.bad(
                &format!("tiers.{name}"),
                &"no realisation",
                "a selection of at least one system and replica",
            );
        }
    }
    let loaded = Loaded {
        manifest: m.clone(),
        path: ck.path.to_path_buf(),
        bytes: vec![],
    };
    for name in m.tiers.keys() {
        loaded.plan(name)?;
    }
    Ok(())
}

/// How many realisations tier `t` plans, counted without building them.
fn planned_count(m: &Manifest, t: &Tier) -> u128 {
    let mut n: u128 = 0;
    for v in variants_of(m, t) {
        for (k, s) in m.systems.iter().enumerate() {
            if let Some((outlets, angles, reps)) = selection(t, v, k, s) {
                n += outlets.len() as u128 * angles.len() as u128 * reps.max(0) as u128;
            }
        }
    }
    n
}

/// The reference (`None`) and the variants tier `t` runs, in manifest order.
fn variants_of<'a>(m: &'a Manifest, t: &Tier) -> Vec<Option<&'a Variant>> {
    std::iter::once(None)
        .chain(
            m.variants
                .iter()
                .filter(|v| t.variants.as_ref().is_none_or(|sel| sel.contains(&v.name)))
                .map(Some),
        )
        .collect()
}

/// What tier `t` with variant `v` runs of system `s` (index `k`): its outlets, angles
/// and realisations per system; `None` when the variant leaves the system out.
fn selection(
    t: &Tier,
    v: Option<&Variant>,
    k: usize,
    s: &SystemSpec,
) -> Option<(Vec<Real>, Vec<Real>, i64)> {
    if v.is_some_and(|v| v.systems.as_ref().is_some_and(|only| !only.contains(&k))) {
        return None;
    }
    // The system's values that the tier's subset keeps (all, without one).
    let pick = |all: &[Real], sub: &Option<Vec<Real>>| -> Vec<Real> {
        all.iter()
            .copied()
            .filter(|x| sub.as_ref().is_none_or(|sub| sub.contains(x)))
            .collect()
    };
    let (outlets, angles) = (
        pick(&s.outlets_d, &t.outlets_d),
        pick(&s.angles_deg, &t.angles_deg),
    );
    // A variant's count replaces the system's (a reduced scene may need more runs
    // than the reference to resolve the same difference); a tier's count caps both.
    let own = v.and_then(|v| v.realisations).unwrap_or(s.realisations);
    let reps = t.realisations.map_or(own, |r| r.min(own));
    Some((outlets, angles, reps))
}

/// Checks a realisation's derived values (after the tier's and variant's changes):
/// what no single field can bound. Err: (what, value, allowed range).
fn check_derived(
    protocol: &Protocol,
    material: &Material,
    width_d: Real,
) -> Result<(), (&'static str, String, String)> {
    let p = protocol;
    if !(material.young.is_finite() && (1e4..=1e12).contains(&material.young)) {
        return Err((
            "Young's modulus (Pa)",
            material.young.to_string(),
            "[10000, 1000000000000]".into(),
        ));
    }
    if !(width_d.is_finite() && width_d <= 1e4) {
        return Err(("cell width (d)", width_d.to_string(), "<= 10000".into()));
    }
    if p.grains as i64 > MAX_GRAINS {
        return Err(("grains", p.grains.to_string(), format!("<= {MAX_GRAINS}")));
    }
    if p.record_interval > p.settle_time_max.min(p.discharge_time_max) {
        return Err((
            "record_interval (s)",
            p.record_interval.to_string(),
            format!(
                "<= the longest settling and discharge, here {} s",
                p.settle_time_max.min(p.discharge_time_max)
            ),
        ));
    }
    if p.jam_interval > p.discharge_time_max {
        return Err((
            "jam_interval (s)",
            p.jam_interval.to_string(),
            format!("<= the longest discharge, here {} s", p.discharge_time_max),
        ));
    }
    let cost = estimated_grain_steps(p, material);
    if !(cost.is_finite() && cost <= MAX_GRAIN_STEPS) {
        return Err((
            "estimated cost (grain-steps = grains × (longest settling + longest discharge) / Δt)",
            format!("{cost:.3e}"),
            format!("<= {MAX_GRAIN_STEPS:e} (about 14 hours of one core)"),
        ));
    }
    Ok(())
}

/// The seed of one realisation: the first 8 bytes (little-endian) of
/// SHA-256("silo-seed-v1" ‖ seed ‖ container ‖ D ‖ α ‖ replica), all little-endian.
/// It depends on the system and replica, never on the tier or the index, so a
/// realisation of a smaller tier is the same realisation as in the paper tier when
/// its scene is the same.
pub fn realisation_seed(
    seed: u64,
    container: Container,
    outlet_d: Real,
    angle_deg: Real,
    replica: u32,
) -> u64 {
    let mut h = Sha256::new();
    h.update(b"silo-seed-v1");
    h.update(seed.to_le_bytes());
    h.update([container as u8]);
    h.update(outlet_d.to_le_bytes());
    h.update(angle_deg.to_le_bytes());
    h.update(replica.to_le_bytes());
    u64::from_le_bytes(h.finalize()[..8].try_into().unwrap())
}

/// The seed of a replica under common random numbers (a variant with
/// `shared_packings`): SHA-256("silo-seed-shared-v1" ‖ seed ‖ container ‖ replica), the
/// same for every D and α of the container.
pub fn shared_seed(seed: u64, container: Container, replica: u32) -> u64 {
    let mut h = Sha256::new();
    h.update(b"silo-seed-shared-v1");
    h.update(seed.to_le_bytes());
    h.update([container as u8]);
    h.update(replica.to_le_bytes());
    u64::from_le_bytes(h.finalize()[..8].try_into().unwrap())
}

/// The packing of the reference's realisation of (`container`, D, α, `replica`) among
/// those planned so far (the reference comes first in a plan).
fn reference_packing(
    planned: &[RealisationSpec],
    container: Container,
    outlet_d: Real,
    angle_deg: Real,
    replica: u32,
) -> Option<Packing> {
    planned
        .iter()
        .find(|s| {
            s.variant.is_none()
                && s.container == container
                && s.outlet_d == outlet_d
                && s.angle_deg == angle_deg
                && s.replica == replica
        })
        .map(RealisationSpec::packing)
}

impl Tier {
    /// The manifest's frames with this tier's changes.
    pub fn frames_of(&self, paper: &FrameSpec) -> FrameSpec {
        FrameSpec {
            interval: paper.interval,
            count: self.frames.unwrap_or(paper.count),
            skip: self.frames_skip.unwrap_or(paper.skip),
            profile_realisations: self
                .profile_realisations
                .unwrap_or(paper.profile_realisations),
            mcap_realisations: self.mcap_realisations.unwrap_or(paper.mcap_realisations),
            profile_window: paper.profile_window,
        }
    }
}

impl Manifest {
    /// The protocol and cell after tier `t`'s overrides and then variant `v`'s (before
    /// the variant's factors).
    pub fn values(&self, t: &Tier, v: Option<&Variant>) -> (ProtocolSpec, CellSpec) {
        let (mut p, mut c) = (self.protocol.clone(), self.cell.clone());
        t.set.apply(&mut p, &mut c);
        if let Some(v) = v {
            v.set.apply(&mut p, &mut c);
        }
        (p, c)
    }
}

impl Loaded {
    /// The SHA-256 of its bytes, as lowercase hex (a plan's `manifest_sha256`).
    pub fn sha256(&self) -> String {
        crate::engine::scene::hex(&Sha256::digest(&self.bytes))
    }

    /// Expands tier `tier` into its realisations, in index order: systems in manifest
    /// order, then outlets, then angles, then replicas.
    pub fn plan(&self, tier: &str) -> Result<Plan, ManifestError> {
        let m = &self.manifest;
        let t = m.tiers.get(tier).ok_or_else(|| ManifestError::NoTier {
            file: self.path.clone(),
            tier: tier.to_string(),
            available: m.tiers.keys().cloned().collect::<Vec<_>>().join(", "),
        })?;
        let p = &m.protocol;
        let d = m.grain_diameter;
        let (tp, tc) = m.values(t, None);
        let mut reductions = Overrides::changes((p, &m.cell), (&tp, &tc));
        if let Some(shared) = t.shared_packings.filter(|&s| s != m.shared_packings) {
            reductions.push(format!(
                "one packing per replica for every silo system (common random numbers): {} → {}",
                if m.shared_packings { "yes" } else { "no" },
                if shared { "yes" } else { "no" }
            ));
        }
        let mut note = |field: &str, paper: String, tier: String| {
            if paper != tier {
                reductions.push(format!("{field}: {paper} → {tier}"));
            }
        };
        let frames = t.frames_of(&m.frames);
        for (what, paper, tier) in [
            ("frames", m.frames.count, frames.count),
            ("frames skipped", m.frames.skip, frames.skip),
            (
                "realisations with profiles",
                m.frames.profile_realisations,
                frames.profile_realisations,
            ),
        ] {
            note(what, paper.to_string(), tier.to_string());
        }

        let mut realisations = vec![];
        for variant in variants_of(m, t) {
            let v = variant.cloned().unwrap_or_default();
            let (vp, vc) = m.values(t, variant);
            let scale = v.grains_factor.unwrap_or(1.0) * v.width_factor.unwrap_or(1.0);
            let grains = (vp.grains as Real * scale).round() as usize;
            let end = (vp.end_count as Real * scale).round() as usize;
            let width = vc.width_d * v.width_factor.unwrap_or(1.0);
            let mut vp = vp;
            if v.set.kinetic_energy.is_none() {
                // Per grain, as the factors scale the grains.
                vp.kinetic_energy =
                    overrides::per_grain(vp.kinetic_energy, vp.grains, grains as Real);
            }
            let mut material = m.material;
            material.young *= v.young_factor.unwrap_or(1.0);
            let shared = v
                .shared_packings
                .or(t.shared_packings)
                .unwrap_or(m.shared_packings);
            let stop_at_window = v.stop_at_window.unwrap_or(false);
            for (k, s) in m.systems.iter().enumerate() {
                let Some((outlets, angles, reps)) = selection(t, variant, k, s) else {
                    continue;
                };
                let reps = reps as u32;
                if variant.is_none() {
                    let fmt = |v: &[Real]| format!("{v:?}");
                    note(
                        &format!("systems[{k}] outlets (d)"),
                        fmt(&s.outlets_d),
                        fmt(&outlets),
                    );
                    note(
                        &format!("systems[{k}] angles (°)"),
                        fmt(&s.angles_deg),
                        fmt(&angles),
                    );
                    note(
                        &format!("systems[{k}] realisations per system"),
                        s.realisations.to_string(),
                        reps.to_string(),
                    );
                }
                for &outlet in &outlets {
                    for &angle in &angles {
                        let cell = Cell::new(
                            s.container,
                            width * d,
                            m.cell.gap_d * d,
                            outlet * d,
                            angle,
                            m.cell.bevel_run_d * d,
                            d,
                        )
                        .map_err(|e| ManifestError::Value {
                            file: self.path.clone(),
                            field: match variant {
                                Some(v) => format!("variants `{}` on systems[{k}]", v.name),
                                None => format!("systems[{k}]"),
                            },
                            value: format!("D = {outlet}, α = {angle}"),
                            range: e.to_string(),
                        })?;
                        for replica in 0..reps {
                            let seed = if shared {
                                shared_seed(m.seed, s.container, replica)
                            } else {
                                realisation_seed(m.seed, s.container, outlet, angle, replica)
                            };
                            let mut protocol = vp.in_si(grains, end, d, seed);
                            protocol.stop_at_window = stop_at_window;
                            if replica == 0 {
                                check_derived(&protocol, &material, width).map_err(
                                    |(what, value, range)| ManifestError::Value {
                                        file: self.path.clone(),
                                        field: match variant {
                                            Some(v) => format!(
                                                "tiers.{tier} with variant `{}` on systems[{k}]: {what}",
                                                v.name
                                            ),
                                            None => format!("tiers.{tier} on systems[{k}]: {what}"),
                                        },
                                        value,
                                        range,
                                    },
                                )?;
                            }
                            let start = match v.paired {
                                Some(true) => Some(Box::new(
                                    reference_packing(&realisations, s.container, outlet, angle, replica)
                                        .ok_or_else(|| ManifestError::Value {
                                            file: self.path.clone(),
                                            field: format!("variants `{}` (paired) on systems[{k}]", v.name),
                                            value: format!("D = {outlet}, α = {angle}, replica {replica}"),
                                            range: format!(
                                                "a replica the reference runs in tier `{tier}` (a paired \
                                                 variant starts from the reference replica's packing)"
                                            ),
                                        })?,
                                )),
                                _ => None,
                            };
                            realisations.push(RealisationSpec {
                                index: realisations.len(),
                                container: s.container,
                                outlet_d: outlet,
                                angle_deg: angle,
                                replica,
                                cell: cell.clone(),
                                protocol,
                                profiles: (replica as i64) < frames.profile_realisations,
                                mcap: (replica as i64) < frames.mcap_realisations,
                                material,
                                variant: variant.map(|v| v.name.clone()),
                                start,
                            });
                        }
                    }
                }
            }
        }
        Ok(Plan {
            tier: tier.to_string(),
            realisations,
            reductions,
            frames,
            manifest_sha256: self.sha256(),
        })
    }
}
