//! The scale study (issue #16, `experiments/scale.ron`): every reduced scene measured
//! against the paper's own scene (6000 grains, 60 d) on the same systems and seeds.
//!
//! Per scene and system: W with its 95% interval (the pooled t interval of
//! [`crate::analysis::SystemRates`], pooled over the systems of that scene only, since
//! the scatter between realisations depends on the scene's size); W(α)/W(0) against the
//! flat silo of the same D and scene; and, for each reduced scene, its difference from
//! the paper scene with an equivalence verdict
//! ([`crate::analysis::stats::Equivalence`]: two one-sided tests at 5%, margins ±3% on
//! W and ±0.03 on the ratios). Jams are counted per scene with the
//! grains discharged, and a rate per discharged grain with its exact (Garwood) interval.
//!
//! Runs that share a packing are not independent (issue #37 items 6–7). Every silo
//! system of one replica of a scene starts from one settled packing (the same seed: the
//! lid covers the bevel, so the closed silo is the same box); a hopper's box depends on
//! its angle, so it settles its own. Hence:
//! - W(α)/W(0) of a silo system is paired: the ratio per replica, its mean with the t
//!   interval over the pairs ([`crate::analysis::paired`]), a pair whose partner jammed
//!   dropped and counted; a hopper's ratio to the flat silo combines independent errors
//!   (delta method, Welch df).
//! - The scatter between runs is pooled over a scene's systems only where Bartlett's
//!   test of equal relative scatter does not reject it at 5%
//!   ([`crate::analysis::stats::bartlett`]); else each system has its own (n − 1 df).
//!   Pooled, its degrees of freedom count packings, not runs: per group of systems that
//!   share packings, the packings with a rate less one (at most the runs' count).
//! - Different scenes settle their own packings (another box), so a reduced scene's
//!   difference from the paper scene combines independent errors; the systems of one
//!   scene share the paper scene's packings, so their comparisons are not independent
//!   tests, and the quick scene's bias over all systems is estimated jointly
//!   ([`bias`]: a jackknife over replicas, the independent unit).
//!
//! The run folder may be unfinished (the full-scale runs take days of one core): the
//! records present are analysed and the report says how many of the plan are in.

mod analyse;
mod bias;
mod findings;
mod profiles;
mod report;
mod scenes;
#[cfg(test)]
mod tests;

pub use analyse::{analyse, cost_section, is_scale};
pub use bias::{bias, Bias};
pub use findings::findings;
pub use profiles::{noise_distance, profile_distance, profile_section, PROFILE_HALF_WIDTH_D};
pub use report::{report, table};
pub use scenes::{scenes, Pooling, Scene, SceneSystem, RATIO_MARGIN, W_MARGIN};
