//! The clogging study of one tier folder: its points, their tail tests, the two forms
//! of ⟨s⟩(D) per angle, the collapse tests and the comparison with the quick tier's
//! jams, from its records.

use super::collapse::{self, Collapse};
use super::exits::Projection;
use super::fits::{compare as compare_forms, Forms};
use super::rates::{compare as compare_jams, JamComparison, Quick};
use super::sizes::{curve_obs, curves, points, tail_tests, Point, TailVerdict};
use crate::analysis::jams::Hazard;
use crate::engine::geometry::Container;
use crate::math::Real;
use crate::record::Record;

/// The seed of the collapse tests' power simulations (stream i: this + i).
pub const POWER_SEED: u64 = 4141;

/// A point's tail test: (its fit, p raw, p Holm-adjusted, verdict).
pub type Tail = (Option<Hazard>, Real, Real, TailVerdict);

/// What step 5 found.
#[derive(Clone, Debug)]
pub enum Jams {
    /// The quick tier's folder is not beside the analysed one.
    Absent,
    /// Compared: the folder read, the rows, the flat silo's D the quick runs lack.
    Compared(Quick, Vec<JamComparison>, Vec<Real>),
}

/// The whole study of one tier folder.
#[derive(Clone, Debug)]
pub struct Study {
    /// Every point, in system order.
    pub points: Vec<Point>,
    /// Their tail tests, in the same order.
    pub tails: Vec<Tail>,
    /// Both forms of ⟨s⟩(D) per angle (container, α), in the points' order.
    pub forms: Vec<((Container, Real), Forms)>,
    /// The projected openings D⊥ of the tier `exits` beside, where there.
    pub exits: Option<Vec<Projection>>,
    /// The collapse tests, angle by angle, each candidate.
    pub collapse: Vec<Collapse>,
    /// Step 5.
    pub jams: Jams,
}

/// The study of `records`, the quick tier's runs `quick` and the projected openings
/// `exits` where found.
pub fn study(
    records: &[Record],
    quick: Option<&Quick>,
    exits: Option<Vec<Projection>>,
) -> Result<Study, String> {
    Ok(of_points(points(records)?, quick, exits))
}

/// The study of `points` (in system order), the quick tier's runs `quick` and the
/// projected openings `exits` where found.
pub fn of_points(
    points: Vec<Point>,
    quick: Option<&Quick>,
    exits: Option<Vec<Projection>>,
) -> Study {
    let tails = tail_tests(&points);
    let forms = curves(&points)
        .into_iter()
        .map(|c| (c, compare_forms(&curve_obs(&points, c))))
        .collect();
    let collapse = collapse::study(&points, exits.as_deref(), POWER_SEED);
    let jams = match quick {
        None => Jams::Absent,
        Some(q) => {
            let (rows, missing) = compare_jams(&points, &q.records);
            Jams::Compared(q.clone(), rows, missing)
        }
    };
    Study {
        points,
        tails,
        forms,
        exits,
        collapse,
        jams,
    }
}
