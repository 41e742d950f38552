//! The Foxglove layout of a scene: a 3D panel framed on the cell and its column, and a
//! plot of the grains remaining. Foxglove's 3D panel orbits its camera about
//! `targetOffset` (its `target` field is ignored), so that is where the column's centre
//! goes, and the distance is what frames the scene at the panel's 45° field of view.

use super::{GRAINS_TOPIC, REMAINING_TOPIC, WALLS_TOPIC};
use crate::math::Real;

/// Packing fraction assumed for the height of a settled column **(choice)**: what the
/// quasi-2D beds of this project settle to, within a few hundredths.
pub const COLUMN_PACKING: Real = 0.6;

/// The background of the 3D panel: a mid grey, against which both ends of the speed
/// ramp ([`super::mcap::speed_colour`]) contrast at least 3:1 (tested; a dark
/// background leaves grains at rest, dark blue, at 1.1:1).
pub const BACKGROUND: &str = "#7c7f86";

/// The height (m) of a settled column of `grains` grains of diameter `d` in a cell
/// `width` wide with a gap `gap` between the plates, at [`COLUMN_PACKING`].
pub fn column_height(grains: usize, d: Real, width: Real, gap: Real) -> Real {
    grains as Real * crate::rate::grain_volume(d) / (COLUMN_PACKING * width * gap)
}

/// The layout (JSON) for a cell `width` wide (m) holding a column `height` tall (m) above
/// the outlet, with grains of diameter `d`: the camera looks along y at the middle of
/// the span from 6 d below the outlet (where grains are removed) to the column's top,
/// from far enough that the span and the width both fit the 45° view with 10% to spare.
pub fn foxglove_layout(width: Real, height: Real, d: Real) -> String {
    let (bottom, top) = (-6.0 * d, height);
    let span = (top - bottom).max(width);
    let distance = 1.1 * 0.5 * span / (22.5 as Real).to_radians().tan();
    let round = |x: Real| (x * 1e4).round() / 1e4;
    let layout = serde_json::json!({
        "configById": {
            "3D!silo": {
                "cameraState": {
                    "distance": round(distance),
                    "perspective": true,
                    "phi": 90,
                    "thetaOffset": 0,
                    "targetOffset": [0, 0, round(0.5 * (bottom + top))],
                    "targetOrientation": [0, 0, 0, 1],
                    "fovy": 45,
                    "near": 0.0005,
                    "far": 10
                },
                "followMode": "follow-none",
                "followTf": "silo",
                "scene": {
                    "enableStats": false,
                    "backgroundColor": BACKGROUND,
                    "transforms": { "showLabel": false, "axisScale": 0.005 }
                },
                "transforms": {},
                "topics": {
                    GRAINS_TOPIC: { "visible": true },
                    WALLS_TOPIC: { "visible": true }
                },
                "layers": {
                    "grid": {
                        "visible": true,
                        "frameLocked": true,
                        "label": "Grid (5 mm)",
                        "instanceId": "silo-grid",
                        "layerId": "foxglove.Grid",
                        "size": 0.1,
                        "divisions": 20,
                        "lineWidth": 1,
                        "color": "#248eff40",
                        "position": [0, 0, 0],
                        "rotation": [90, 0, 0]
                    }
                },
                "imageMode": {}
            },
            "Plot!remaining": {
                "title": "grains remaining",
                "paths": [
                    { "value": format!("{REMAINING_TOPIC}.remaining"), "enabled": true, "timestampMethod": "receiveTime" }
                ],
                "showXAxisLabels": true,
                "showYAxisLabels": true,
                "showLegend": true,
                "legendDisplay": "floating",
                "isSynced": true,
                "xAxisVal": "timestamp"
            }
        },
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": { "speed": 1 },
        "layout": {
            "first": "3D!silo",
            "second": "Plot!remaining",
            "direction": "row",
            "splitPercentage": 72
        }
    });
    serde_json::to_string_pretty(&layout).expect("a layout serialises") + "\n"
}

/// WCAG's contrast ratio of two sRGB colours (components in [0, 1]).
pub fn contrast(a: [Real; 3], b: [Real; 3]) -> Real {
    let lum = |c: [Real; 3]| {
        let f = |x: Real| {
            if x <= 0.04045 {
                x / 12.92
            } else {
                ((x + 0.055) / 1.055).powf(2.4)
            }
        };
        0.2126 * f(c[0]) + 0.7152 * f(c[1]) + 0.0722 * f(c[2])
    };
    let (la, lb) = (lum(a), lum(b));
    (la.max(lb) + 0.05) / (la.min(lb) + 0.05)
}

/// `#rrggbb` as sRGB components in [0, 1] (None if it is not one).
pub fn hex_colour(s: &str) -> Option<[Real; 3]> {
    let h = s.strip_prefix('#').filter(|h| h.len() == 6)?;
    let c = |k: usize| {
        u8::from_str_radix(&h[k..k + 2], 16)
            .ok()
            .map(|v| v as Real / 255.0)
    };
    Some([c(0)?, c(2)?, c(4)?])
}
