//! `silo`: a bit-reproducible discrete-element model of spheres draining from a
//! quasi-two-dimensional silo with a bevelled outlet, and from a hopper.
//!
//! The [`engine`] integrates Hertz–Mindlin spheres with tangential history
//! ([`engine::contact`]) between exact wall primitives ([`engine::geometry`]) with
//! velocity Verlet ([`engine::pipeline`]). A realisation is a pure function of its
//! inputs: pairs are visited and forces summed in a fixed, documented order
//! ([`engine::grid`]), transcendental functions come from `libm` ([`math`]), and
//! [`engine::scene::Scene::state_hash`] pins the bits. Around it: the experiment
//! protocol ([`pour`], [`protocol`]), the manifests and their runner ([`manifest`],
//! [`runner`], [`campaign`]), the outputs ([`record`], [`verify`]), the discharge
//! rate ([`rate`]) and the [`analysis`].
#![warn(missing_docs)]

pub mod analysis;
pub mod campaign;
pub mod engine;
pub mod fixture;
pub mod folder;
pub mod manifest;
pub mod math;
pub mod plot;
pub mod pour;
pub mod protocol;
pub mod rate;
pub mod record;
pub mod rng;
pub mod runner;
pub mod verify;

/// The engine's version, written into every output.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Writes one line to standard error, never panicking: a closed or full standard
/// error loses the line, not the run (`eprintln!` would panic).
pub fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// [`fn@say`] with `format!` arguments.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::say(&format!($($t)*)) };
}
