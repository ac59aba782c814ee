//! Error metrics, defined once in `docs/methods.md` and used by every report, test and chart.

use relume_probe::{Direction, luminance};

use crate::{Irradiance, Rgb};

/// `n` directions spread evenly over the sphere (a Fibonacci lattice): the validation set of a
/// bare prefilter.
pub fn fibonacci(n: usize) -> Vec<Direction> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let phi = golden * i as f64;
            Direction::new(glam::Vec3::new((r * phi.cos()) as f32, y as f32, (r * phi.sin()) as f32))
                .unwrap_or(Direction::Y)
        })
        .collect()
}

/// Relative errors count only where E_ref is at least this fraction of the mean E_ref.
pub const RELATIVE_FLOOR: f64 = 0.05;

/// How far an evaluator is from the reference, on luminance of E/π.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// RMS of |E − E_ref| / E_ref over the counted directions.
    pub rel_rms: f64,
    /// Max of the same.
    pub rel_max: f64,
    /// RMS of |E − E_ref| / mean(E_ref) over all directions.
    pub norm_rms: f64,
    /// Max of the same.
    pub norm_max: f64,
    /// Directions in the relative error (E_ref ≥ 5% of its mean).
    pub counted: usize,
    /// Directions left out of the relative error, by definition, because E_ref is tiny there.
    pub excluded: usize,
}

/// Compares `values` with `reference`, direction by direction.
pub fn compare(values: &[Rgb<f32>], reference: &[Rgb<f32>]) -> ErrorStats {
    let lum: Vec<(f64, f64)> =
        values.iter().zip(reference).map(|(v, r)| (luminance(*v) as f64, luminance(*r) as f64)).collect();
    let n = lum.len().max(1) as f64;
    let mean = lum.iter().map(|(_, r)| r).sum::<f64>() / n;
    let mut s = ErrorStats::default();
    let (mut rel2, mut norm2) = (0.0, 0.0);
    for &(e, r) in &lum {
        // Not a number is no agreement: f64::max would drop it, and report 0.
        let diff = match (e - r).abs() {
            d if d.is_nan() => f64::INFINITY,
            d => d,
        };
        // A black reference has no scale; report absolute differences then.
        let norm = if mean > 0.0 { diff / mean } else { diff };
        norm2 += norm * norm;
        s.norm_max = s.norm_max.max(norm);
        if mean > 0.0 && r >= RELATIVE_FLOOR * mean {
            let rel = diff / r;
            rel2 += rel * rel;
            s.rel_max = s.rel_max.max(rel);
            s.counted += 1;
        } else {
            s.excluded += 1;
        }
    }
    s.norm_rms = (norm2 / n).sqrt();
    s.rel_rms = if s.counted > 0 { (rel2 / s.counted as f64).sqrt() } else { 0.0 };
    s
}

/// Evaluates `irradiance` on `normals` and compares it with `reference` values there.
pub fn measure(irradiance: &dyn Irradiance, normals: &[Direction], reference: &[Rgb<f32>]) -> ErrorStats {
    compare(&irradiance.eval_batch(normals), reference)
}
