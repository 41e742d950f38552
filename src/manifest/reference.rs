//! The manifest reference (`docs/manifest.md`): every field a manifest may hold, its
//! unit, what it allows and what it means. The real-valued ranges are read from the
//! table validation checks them against ([`super::in_range`]), so they cannot drift; a
//! test checks that the committed file is this text and that it names every field the
//! schema has.

use super::{in_range, MAX_GRAINS};

/// What a field allows: a range of the validation table, or words.
enum Allowed {
    /// A real checked by [`in_range`] under this name.
    Range(&'static str),
    /// Words.
    Text(&'static str),
}

use Allowed::{Range, Text};

/// One section of the reference: its title, a line on it, and (field, unit, allowed,
/// meaning) rows.
type Section = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str, Allowed, &'static str)],
);

const COUNT: &str = "an integer in [1, MAX_GRAINS]";

const SECTIONS: &[Section] = &[
    (
        "Top level",
        "`Experiment(...)`; every field required unless a default is named.",
        &[
            ("version", "", Text("2 (version 1 is read too)"), "schema version: 2 nests a tier's or a variant's overrides in `set`; version 1 wrote them flat beside its own fields"),
            ("name", "", Text("a word (letters, digits, '.', '_', '-')"), "the experiment: its output folder's name"),
            ("description", "", Text("text"), "what the experiment is (which figure)"),
            ("seed", "", Text("an integer in [0, 2⁶⁴)"), "master seed: each realisation's seed is derived from it and the realisation"),
            ("grain_diameter", "m", Range("grain_diameter"), "grain diameter d, the unit of every `_d` field"),
            ("material", "", Text("see Material"), "grains, and walls unless they have their own"),
            ("cell", "", Text("see Cell"), "sizes of the cell"),
            ("protocol", "", Text("see Protocol"), "SPEC §6's values"),
            ("systems", "", Text("at least one; see Systems"), "containers, outlets, angles, realisations"),
            ("frames", "", Text("see Frames"), "what the discharge records"),
            ("tiers", "", Text("a map name → tier; `paper` overrides nothing"), "reduced versions of the experiment"),
            ("variants", "", Text("default none"), "knobs turned away from the reference (speed–accuracy)"),
            ("shared_packings", "", Text("true or false, default false"), "common random numbers for the reference: the pour's seed depends on the container and replica only"),
        ],
    ),
    (
        "Material",
        "`material: (density: …, young: …, poisson: …, restitution: …, friction: …)`: the grains', and the walls' unless `wall` or `wall_kinds` is set.",
        &[
            ("density", "kg/m³", Range("material.density"), "ρ"),
            ("young", "Pa", Range("material.young"), "Young's modulus Y"),
            ("poisson", "", Text("(-1, 0.5]"), "Poisson's ratio ν"),
            ("restitution", "", Text("[0, 1]"), "coefficient of restitution e (head-on, sets the damping); e = 0 gives β = −1, which the Hertz law does not make perfectly plastic"),
            ("friction", "", Text("[0, 10]"), "Coulomb friction μ"),
            ("clamp_normal", "", Text("true or false, default false"), "clamp the normal force at zero (LIGGGHTS `limitForce on`), walls too; off in the paper"),
            ("wall", "", Text("see Wall material; default the grains' material"), "the walls' own material"),
            ("wall_kinds", "", Text("see Wall kinds; default none"), "a material for one kind of wall, over `wall`"),
        ],
    ),
    (
        "Wall material",
        "`material: (…, wall: (elasticity: rigid, restitution: 0.9, friction: 0.3))`: every wall alike, but a kind that `wall_kinds` gives its own. Y* and G* mix the grains' and the walls' values (SPEC §3); e and μ of a grain–wall contact are the wall's. A kind's material in `wall_kinds` has these fields too.",
        &[
            ("elasticity", "", Text("`rigid`, or `elastic(young: …, poisson: …)`"), "a rigid wall (Y → ∞: Y* = Y/(1 − ν²) of the grain), or the wall's Young's modulus and Poisson's ratio"),
            ("young", "Pa", Range("material.wall.young"), "the wall's Young's modulus, in `elastic(…)`"),
            ("poisson", "", Text("(-1, 0.5]"), "the wall's Poisson's ratio, in `elastic(…)`"),
            ("restitution", "", Text("[0, 1]"), "e of a grain–wall contact"),
            ("friction", "", Text("[0, 10]"), "μ of a grain–wall contact"),
        ],
    ),
    (
        "Wall kinds",
        "`material: (…, wall_kinds: (plates: (elasticity: elastic(young: 6.3e10, poisson: 0.23), restitution: 0.9, friction: 0.2)))`: each kind optional, a Wall material; a kind without one has `wall`'s (or the grains'). Its fields' errors name it, as `material.wall_kinds.plates.young`.",
        &[
            ("plates", "", Text("see Wall material; default `wall`'s"), "the front and back plates at y = ±l/2 (glass in real quasi-2D silos)"),
            ("floor", "", Text("see Wall material; default `wall`'s"), "the floor with its outlet and bevel, the hopper's inclined walls, and the lid that closes the outlet during the pour (the silo's is the flat floor itself)"),
            ("sides", "", Text("see Wall material; default `wall`'s"), "the hopper's vertical side walls at x = ±width/2 (the silo has none: it is periodic in x)"),
        ],
    ),
    (
        "Cell",
        "`cell: (width_d: …, gap_d: …, bevel_run_d: …)`, in grain diameters d.",
        &[
            ("width_d", "d", Range("cell.width_d"), "periodic length of the silo; distance between the hopper's walls (at least D + 2τ + 4 for every D); *override*"),
            ("gap_d", "d", Text("(1, 4]"), "gap between the plates (quasi-2D)"),
            ("bevel_run_d", "d", Range("cell.bevel_run_d"), "horizontal run τ of the bevel"),
        ],
    ),
    (
        "Protocol",
        "`protocol: (...)`, SPEC §6. A tier or a variant may set the fields marked *override*, here and in Cell, in its `set: (…)`.",
        &[
            ("grains", "", Text(COUNT), "grains poured N (*override*)"),
            ("dt_fraction", "T_R", Range("dt_fraction"), "time step as a fraction of the Rayleigh time (*override*)"),
            ("skin_d", "d", Range("skin_d"), "neighbour-list skin (*override*; changes no bit, only the time)"),
            ("max_overlap_d", "d", Range("max_overlap_d"), "overlap guard: a larger overlap stops the run (time step too large)"),
            ("kinetic_energy", "J", Range("kinetic_energy"), "threshold of settling and jamming, for these grains; scaled per grain when a tier changes the grains (*override*)"),
            ("settle_speed", "m/s", Range("settle_speed"), "settled also needs the 99th-percentile grain speed below this (*override*)"),
            ("settle_time_max", "s", Range("settle_time_max"), "settling ends after this long at most (*override*)"),
            ("record_interval", "s", Range("record_interval"), "interval of the remaining count N(t)"),
            ("jam_interval", "s", Range("jam_interval"), "interval of the jam check"),
            ("end_count", "", Text(COUNT), "finished when fewer grains than this remain (*override*)"),
            ("discharge_time_max", "s", Range("discharge_time_max"), "the discharge stops (timed out) after this long (*override*)"),
            ("removal_depth_d", "d", Range("removal_depth_d"), "grains are removed this far below the lip (*override*)"),
            ("clogging", "", Text("`(avalanches: …)`, an integer in [1, 100000]; default none"), "the clogging protocol (SPEC §9): clogs are broken and the flow goes on, grains that left put back on top, until this many avalanches or `discharge_time_max`"),
            ("clogging.exit_sample", "s", Range("exit_sample"), "look for grains crossing the lip this often and record their velocities there (the clogging study, `src/protocol/exits.rs`); at most `record_interval`; default none (*override*, where `clogging` is set)"),
        ],
    ),
    (
        "Systems",
        "`systems: [(container: silo, outlets_d: [5.5, 6], angles_deg: [0, 45], realisations: 20), …]`: every (outlet, angle) is a system.",
        &[
            ("container", "", Text("`silo` or `hopper`"), "flat-bottomed silo with a bevelled outlet, or a hopper of that angle"),
            ("outlets_d", "d", Text("each > 1"), "outlet widths D"),
            ("angles_deg", "°", Text("each in [0, 90)"), "bevel or hopper angles α"),
            ("realisations", "", Text("an integer in [1, 100000]"), "realisations per system"),
        ],
    ),
    (
        "Frames",
        "`frames: (interval: …, count: …, skip: …, profile_realisations: …, mcap_realisations: …)`.",
        &[
            ("interval", "s", Range("frames.interval"), "interval between frames of the discharge"),
            ("count", "", Text("an integer in [0, 100000]"), "frames recorded from the opening (*tier*: `frames`)"),
            ("skip", "", Text("an integer in [0, 100000]"), "frames discarded at the start of the velocity profiles (*tier*: `frames_skip`)"),
            ("profile_realisations", "", Text("an integer in [0, 100000]"), "the first this many replicas of each system accumulate velocity profiles (*tier* too)"),
            ("mcap_realisations", "", Text("an integer in [0, 100000]"), "the first this many replicas of each system write an MCAP trajectory (*tier* too)"),
            ("profile_window", "", Text("(lo, hi), 0 <= lo < hi <= 1; default every frame"), "profiles only between these fractions of the grains that leave, e.g. (0.2, 0.8)"),
        ],
    ),
    (
        "Tiers",
        "`tiers: { \"quick\": (description: …, set: (grains: 600, width_d: 20.0)), … }`: each field optional.",
        &[
            ("description", "", Text("text"), "what the tier is for"),
            ("realisations", "", Text("an integer in [1, 100000]"), "at most this many realisations per system"),
            ("outlets_d", "d", Text("a subset of the systems'"), "only these outlet widths"),
            ("angles_deg", "°", Text("a subset of the systems'"), "only these angles"),
            ("frames", "", Text("an integer in [0, 100000]"), "frames recorded"),
            ("frames_skip", "", Text("an integer in [0, 100000]"), "frames skipped at the start of the profiles"),
            ("profile_realisations", "", Text("an integer in [0, 100000]"), "replicas per system with profiles"),
            ("mcap_realisations", "", Text("an integer in [0, 100000]"), "replicas per system with MCAP files"),
            ("variants", "", Text("names of variants"), "only these variants (every variant when absent)"),
            ("shared_packings", "", Text("true or false"), "common random numbers in this tier, for the reference and every variant that does not set its own"),
            ("set", "", Text("`(…)`: any *override* of Protocol and `width_d` of Cell, each once; default none"), "the protocol and cell values the tier sets"),
        ],
    ),
    (
        "Variants",
        "`variants: [(name: …, knob: …, value: …, …, set: (dt_fraction: 0.2)), …]`.",
        &[
            ("name", "", Text("a word, no two alike"), "the prefix of its records' names"),
            ("knob", "", Text("text, not empty"), "the knob it turns: the chart's series"),
            ("value", "", Text("text"), "the knob's value in words"),
            ("systems", "", Text("indices into `systems`, none twice"), "only these systems (all when absent)"),
            ("realisations", "", Text("an integer in [1, 100000]"), "this many per system instead of the system's (at most the tier's)"),
            ("young_factor", "", Text("[0.001, 1000]"), "Young's modulus times this (an elastic wall's too); the time step follows as a fraction of the Rayleigh time"),
            ("friction", "", Text("[0, 10]"), "the Coulomb friction μ of grains and walls (a wall material's too) instead of the material's"),
            ("grains_factor", "", Text("[0.001, 1000]"), "grains and end count times this, at the same width"),
            ("width_factor", "", Text("[0.001, 1000], leaving the width >= D + 2τ + 4"), "width times this, grains and end count alike: the same column height"),
            ("shared_packings", "", Text("true or false"), "common random numbers for this variant"),
            ("paired", "", Text("true or false; not with the scene's or settling's fields"), "discharge from the reference replica's settled packing (re-settled at a changed material)"),
            ("stop_at_window", "", Text("true or false"), "stop the discharge once the rate window has closed: the same W, bit for bit, for less cost"),
            ("set", "", Text("`(…)`: any *override* of Protocol and `width_d` of Cell, each once; default none"), "the protocol and cell values the variant sets, over the tier's"),
        ],
    ),
];

/// The reference as Markdown: a table per section.
pub fn reference() -> String {
    let mut out = String::from(
        "# Manifest reference\n\n\
         Every field of an experiment manifest (`experiments/*.ron`, RON), its unit, what it \
         allows and what it means. Generated by `silo manifest-reference` from the table that \
         validation uses (a test checks this file against it): a value outside its range is \
         refused before anything runs, with the file, the field and the range. Lengths are in \
         grain diameters d where a name ends in `_d`, angles in degrees, times in seconds, \
         energies in joules; T_R is the Rayleigh time of a grain.\n",
    );
    for (title, line, rows) in SECTIONS {
        out.push_str(&format!(
            "\n## {title}\n\n{line}\n\n| field | unit | allowed | meaning |\n| --- | --- | --- | --- |\n"
        ));
        for (field, unit, allowed, meaning) in rows.iter() {
            let allowed = match allowed {
                Range(key) => in_range(key, Real::NAN).unwrap_err(),
                Text(t) => t.replace("MAX_GRAINS", &MAX_GRAINS.to_string()),
            };
            out.push_str(&format!("| `{field}` | {unit} | {allowed} | {meaning} |\n"));
        }
    }
    out
}

/// The fields the reference names, per section title.
pub fn fields(section: &str) -> Vec<&'static str> {
    SECTIONS
        .iter()
        .filter(|s| s.0 == section)
        .flat_map(|s| s.2.iter().map(|r| r.0))
        .collect()
}

use crate::math::Real;
