//! Measurements on recorded runs (SPEC §7).

pub mod rate;
