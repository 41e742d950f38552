//! `silo`: a bit-reproducible discrete-element model of spheres draining from a
//! quasi-two-dimensional silo with a bevelled outlet, and from a hopper.
//!
//! The engine integrates Hertz–Mindlin spheres with tangential history
//! ([`contact`]) between exact wall primitives ([`geometry`]) with velocity Verlet
//! ([`pipeline`]). A realisation is a pure function of its inputs: pairs are visited
//! and forces summed in a fixed, documented order ([`grid`]), transcendental functions
//! come from `libm` ([`math`]), and [`scene::Scene::state_hash`] pins the bits.
#![warn(missing_docs)]

pub mod analysis;
pub mod campaign;
pub mod contact;
pub mod fixture;
pub mod geometry;
pub mod grid;
pub mod kernel;
pub mod manifest;
pub mod material;
pub mod math;
pub mod particles;
pub mod parts;
pub mod pipeline;
pub mod plot;
pub mod pour;
pub mod protocol;
pub mod record;
pub mod rng;
pub mod runner;
pub mod scene;
pub mod team;
pub mod verify;

/// The engine's version, written into every output.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Writes one line to standard error, never panicking: a closed or full standard
/// error loses the line, not the run (`eprintln!` would panic).
pub fn say(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// [`say`] with `format!` arguments.
#[macro_export]
macro_rules! say {
    ($($t:tt)*) => { $crate::say(&format!($($t)*)) };
}
