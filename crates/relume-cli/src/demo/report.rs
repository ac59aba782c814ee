//! The demo's `report.json`: what it generated, what the solver recovered, and how far that is
//! from the truth the demo knows.

use relume_albedo::Solution;
use relume_prefilter::auto::Choice;
use serde::Serialize;

use super::{EXPOSURE, Errors, NOISE, TEXTURE, World};
use crate::stages::Timings;

#[derive(Serialize)]
struct Sky {
    model: &'static str,
    mapping_seen_by_solver: &'static str,
    power: [f64; 3],
    mirrorball_power: [f64; 3],
}

#[derive(Serialize)]
struct Studio {
    model: &'static str,
    power: [f64; 3],
}

#[derive(Serialize)]
struct Probes {
    a: Sky,
    b: Studio,
}

#[derive(Serialize)]
struct Capture {
    exposure_unknown_to_solver: f32,
    noise_rel_sd: f32,
    texture: [usize; 2],
}

#[derive(Serialize)]
struct Estimate {
    rel_rms: f64,
    rel_max: f64,
}

impl Estimate {
    fn of(choice: &Choice) -> Estimate {
        Estimate { rel_rms: choice.chosen.error.rel_rms, rel_max: choice.chosen.error.rel_max }
    }
}

#[derive(Serialize)]
struct Texels {
    covered: usize,
    valid: usize,
    below_floor: usize,
    filled: usize,
}

#[derive(Serialize)]
struct AlbedoError {
    mean_rel: f64,
    p95_rel: f64,
}

#[derive(Serialize)]
struct Delight {
    method: String,
    estimated_error: Estimate,
    calibration_scale: f32,
    recovered_exposure: f32,
    texels: Texels,
    albedo_error_vs_truth: AlbedoError,
    /// The paper's model on the same capture: the mesh's shadows left in the albedo.
    albedo_error_without_visibility: AlbedoError,
    /// Shadows but no interreflection: the light the mesh throws on itself left in the albedo.
    albedo_error_without_interreflection: AlbedoError,
}

#[derive(Serialize)]
struct ViewError {
    mean_rel: f64,
}

#[derive(Serialize)]
struct Relight {
    method: String,
    estimated_error: Estimate,
    view_error_vs_truth: ViewError,
}

/// The demo's report.
#[derive(Serialize)]
pub struct DemoReport {
    /// The mirror ball's bracket, merged back.
    pub ball_capture: Option<super::bracket::BallCapture>,
    probes: Probes,
    capture: Capture,
    delight: Delight,
    relight: Relight,
    panel: [&'static str; 4],
    raw_capture_display_gain: f32,
    /// Per stage, then the total.
    pub timings_ms: Timings,
}

/// The report of a run that delit with `choices.0` and relit with `choices.1`.
pub fn report(
    world: &World,
    solution: &Solution,
    choices: (&Choice, &Choice),
    errors: &Errors,
    raw_gain: f32,
    timings: Timings,
) -> DemoReport {
    let c = solution.counts;
    DemoReport {
        ball_capture: None,
        probes: Probes {
            a: Sky {
                model: "Preetham 1999, turbidity 3, sun 35° up",
                mapping_seen_by_solver: "mirrorball",
                power: world.sky.stats().power,
                mirrorball_power: world.ball.stats().power,
            },
            b: Studio { model: "studio: key, fill and rim lights", power: world.studio.stats().power },
        },
        capture: Capture {
            exposure_unknown_to_solver: EXPOSURE,
            noise_rel_sd: NOISE,
            texture: [TEXTURE.0, TEXTURE.1],
        },
        delight: Delight {
            method: choices.0.chosen.method.label(),
            estimated_error: Estimate::of(choices.0),
            calibration_scale: solution.scale,
            recovered_exposure: 1.0 / solution.scale,
            texels: Texels {
                covered: c.covered,
                valid: c.valid,
                below_floor: c.below_floor,
                filled: c.filled,
            },
            albedo_error_vs_truth: AlbedoError { mean_rel: errors.mean, p95_rel: errors.p95 },
            albedo_error_without_interreflection: AlbedoError {
                mean_rel: errors.shadowed.0,
                p95_rel: errors.shadowed.1,
            },
            albedo_error_without_visibility: AlbedoError {
                mean_rel: errors.paper.0,
                p95_rel: errors.paper.1,
            },
        },
        relight: Relight {
            method: choices.1.chosen.method.label(),
            estimated_error: Estimate::of(choices.1),
            view_error_vs_truth: ViewError { mean_rel: errors.view },
        },
        panel: [
            "raw capture (exposure-matched) in the studio",
            "relit diffuse map without visibility (the paper's model)",
            "relit diffuse map with visibility",
            "ground truth",
        ],
        raw_capture_display_gain: raw_gain,
        timings_ms: timings,
    }
}
