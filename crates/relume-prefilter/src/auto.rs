//! `auto`: the cheapest method whose measured error meets the asked tolerance, for this probe
//! and these normals.

use std::time::Instant;

use relume_probe::{Direction, Probe};

use crate::metrics::{ErrorStats, measure};
use crate::{
    Error, ExactIrradiance, HybridIrradiance, HybridParams, Irradiance, McLookup, McParams, McSampling,
    Method, Remainder, Window, build,
};

/// One candidate that `auto` built and measured.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The method.
    pub method: Method,
    /// Its error against the reference on the validation normals.
    pub error: ErrorStats,
    /// Time to build it, in seconds.
    pub build_seconds: f64,
    /// Time per evaluated normal, in seconds.
    pub eval_seconds_per_normal: f64,
}

impl Trial {
    /// Estimated seconds to build it and evaluate `normals` normals.
    pub fn cost(&self, normals: usize) -> f64 {
        self.build_seconds + self.eval_seconds_per_normal * normals as f64
    }
}

/// What `auto` chose, and everything it tried on the way.
pub struct Choice {
    /// The chosen evaluator.
    pub irradiance: Box<dyn Irradiance>,
    /// The winning trial.
    pub chosen: Trial,
    /// Whether the chosen method meets the tolerance (false only if nothing did and the exact
    /// method at level 0 was the last resort).
    pub meets_tolerance: bool,
    /// Every candidate in the order tried.
    pub tried: Vec<Trial>,
    /// Seconds spent on the reference.
    pub reference_seconds: f64,
    /// The level of the exact quadrature used as the reference.
    pub reference_level: u32,
}

/// The default cube-face size of a table: 6 · 32² = 6144 exact evaluations. Bilinear lookups
/// add 1.5% max (0.12% rms) to exact on kiara_1_dawn at 32, and 0.35% at 64: the error falls
/// with the square of the face size. `auto` tries faces from 32 to 64.
pub const TABLE_FACE: usize = 32;

/// Every method `auto` considers.
pub fn candidates() -> Vec<Method> {
    let mut out = Vec::new();
    for (order, window) in
        [(1, Window::None), (2, Window::None), (2, Window::Hann), (3, Window::Hann), (4, Window::Hann)]
    {
        out.push(Method::Sh { order, window });
    }
    for remainder in [Remainder::Sh(2), Remainder::Sh(4), Remainder::Exact(4), Remainder::Exact(3)] {
        out.push(Method::Hybrid(HybridParams { remainder, ..HybridParams::default() }));
    }
    for (order, window) in [(6, Window::Hann), (8, Window::Hann)] {
        out.push(Method::Sh { order, window });
    }
    for samples in [256, 1024, 4096] {
        out.push(Method::Mc(McParams {
            samples,
            sampling: McSampling::Mis,
            lookup: McLookup::Point,
            ..McParams::default()
        }));
    }
    // The interpolation error falls with the square of the face, so faces grow in small steps.
    for (level, face) in [(3, 32), (3, 40), (3, 48), (3, 64), (2, 64), (1, 64)] {
        out.push(Method::Table { level, face });
    }
    for level in [4, 3, 2, 1] {
        out.push(Method::Exact { level });
    }
    out
}

/// A rough model of the seconds a method takes to build over `pixels` probe pixels and to
/// evaluate `normals` normals, fitted to this machine's measurements (`docs/methods.md`). It only
/// orders the candidates; `auto` measures the real cost of what it tries.
pub fn estimated_seconds(method: &Method, pixels: usize, normals: usize) -> f64 {
    let (p, n) = (pixels as f64, normals as f64);
    let sh = |order: usize| {
        let k = ((order + 1) * (order + 1)) as f64;
        let build = if order <= 2 { 6.5e-9 * p } else { 1.7e-9 * p * k };
        build + 4e-7 * n
    };
    let exact = |level: u32| 5e-9 * p + 1e-9 * p / 4f64.powi(level as i32) * n;
    match method {
        Method::Sh { order, .. } => sh(*order),
        Method::Exact { level } => exact(*level),
        Method::Hybrid(h) => {
            let remainder = match h.remainder {
                Remainder::Sh(order) => sh(order),
                Remainder::Exact(level) => exact(level),
            };
            2.3e-8 * p + remainder + 1e-6 * n
        }
        Method::Mc(m) => 3e-8 * p + 2.2e-7 * m.samples as f64 * n,
        Method::Table { level, face } => {
            5e-9 * p + 1e-9 * p / 4f64.powi(*level as i32) * (6 * face * face) as f64 + 5e-8 * n
        }
    }
}

/// The level of the exact quadrature behind the reference for `probe`: the coarsest that keeps
/// at least [`REFERENCE_CELLS`] cells (and divides a cube face), so 2 for a 1024 × 512 probe,
/// 1 from 2^16 pixels, 0 below, and 4 for a 4096 × 2048 one.
pub fn reference_level(probe: &Probe) -> u32 {
    let pixels = probe.image().pixels().len();
    let face = probe.geometry().face_size();
    let fits = |level: u32| (pixels >> (2 * level)) >= REFERENCE_CELLS;
    let divides = |level: u32| face.is_none_or(|f| f % (1usize << level) == 0);
    let mut level = 0;
    while level < 12 && fits(level + 1) && divides(level + 1) {
        level += 1;
    }
    level
}

/// The reference averages the probe into no fewer cells than this: 4 × 4 blocks of a 1024 × 512
/// lat-long, blocks of about 1.4°. A larger probe gets larger blocks of the same angular size,
/// so that the reference costs the same at 4k as at 1k.
pub const REFERENCE_CELLS: usize = 1 << 14;

/// The reference every error estimate is measured against: the compact bright sources
/// integrated exactly at sub-pixel resolution, and the rest by exact quadrature at
/// [`reference_level`]. Averaging a small sun into 2×2 blocks moves its energy enough to matter
/// near its terminator; keeping it out of the blocks does not. Against exact level 0 on 1024
/// Fibonacci normals: 0.02% (Venice) and 0.06% (kiara_1_dawn) at level 2; 0.5% on a 384² mirror
/// ball of a sky with a 1.5° sun, where exact level 1 alone is 1.5% off.
pub fn reference(probe: &Probe) -> Result<HybridIrradiance, Error> {
    HybridIrradiance::new(
        probe,
        &HybridParams { remainder: Remainder::Exact(reference_level(probe)), ..HybridParams::default() },
    )
}

/// Tries [`candidates`] from the cheapest estimate up, for `expected_normals` normals, and
/// returns the first whose maximum relative error over `validation` is at most `tolerance`
/// against [`reference()`]. If nothing meets the tolerance it falls back to exact quadrature at
/// level 0.
pub fn choose(
    probe: &Probe,
    tolerance: f64,
    validation: &[Direction],
    expected_normals: usize,
) -> Result<Choice, Error> {
    if tolerance.is_nan() || tolerance <= 0.0 {
        return Err(Error::parameter(
            "tolerance",
            format!("the tolerance must be positive, got {tolerance}"),
        ));
    }
    if validation.is_empty() {
        return Err(Error::parameter("validation", "auto needs at least one validation normal"));
    }
    let t0 = Instant::now();
    let pixels = probe.image().pixels().len();
    let level = reference_level(probe);
    let reference = reference(probe)?.eval_batch(validation);
    let reference_seconds = t0.elapsed().as_secs_f64();
    let mut tried = Vec::new();
    let mut best: Option<(Trial, Box<dyn Irradiance>)> = None;
    // Candidates come cheapest first, so the first that meets the tolerance wins.
    // An exact candidate no coarser than the reference would be measured against itself.
    let mut ordered: Vec<Method> = candidates()
        .into_iter()
        .filter(|m| !matches!(m, Method::Exact { level: l } if *l <= level))
        .collect();
    ordered.sort_by(|a, b| {
        estimated_seconds(a, pixels, expected_normals).total_cmp(&estimated_seconds(
            b,
            pixels,
            expected_normals,
        ))
    });
    for method in ordered {
        let t = Instant::now();
        let irradiance = build(probe, &method)?;
        let build_seconds = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let error = measure(irradiance.as_ref(), validation, &reference);
        let eval_seconds_per_normal = t.elapsed().as_secs_f64() / validation.len() as f64;
        let trial = Trial { method, error, build_seconds, eval_seconds_per_normal };
        tried.push(trial.clone());
        if error.rel_max <= tolerance {
            best = Some((trial, irradiance));
            break;
        }
    }
    let (chosen, irradiance, meets_tolerance) = match best {
        Some((trial, irradiance)) => (trial, irradiance, true),
        None => {
            let t = Instant::now();
            let irradiance: Box<dyn Irradiance> = Box::new(ExactIrradiance::new(probe, 0)?);
            let build_seconds = t.elapsed().as_secs_f64();
            let error = measure(irradiance.as_ref(), validation, &reference);
            let trial = Trial {
                method: Method::Exact { level: 0 },
                error,
                build_seconds,
                eval_seconds_per_normal: 0.0,
            };
            tried.push(trial.clone());
            let meets = error.rel_max <= tolerance;
            (trial, irradiance, meets)
        }
    };
    Ok(Choice { irradiance, chosen, meets_tolerance, tried, reference_seconds, reference_level: level })
}
