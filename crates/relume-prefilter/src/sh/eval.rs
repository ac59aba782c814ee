//! Irradiance from SH coefficients, and how negative the truncated series gets.

use std::f64::consts::PI;

use relume_probe::Direction;

use super::{MAX_ORDER, Window, clamped_cosine, coefficient_count, eval_basis};
use crate::{Irradiance, Rgb};

/// E/π from radiance SH coefficients: Σ (Â_l/π) σ_l L_lm Y_lm(n), clamped at 0.
pub struct ShIrradiance {
    order: usize,
    /// (Â_l/π) σ_l L_lm, ready to dot with the basis.
    weights: Vec<Rgb<f64>>,
    clamped: std::sync::atomic::AtomicU64,
}

impl ShIrradiance {
    /// Convolves radiance coefficients `coefficients` (of order `order`) with the clamped cosine.
    pub fn new(coefficients: &[Rgb<f64>], order: usize, window: Window) -> ShIrradiance {
        let weights = (0..coefficient_count(order))
            .map(|i| {
                let l = (i as f64).sqrt() as usize;
                let k = clamped_cosine(l) / PI * window.weight(l, order);
                coefficients.get(i).copied().unwrap_or([0.0; 3]).map(|c| c * k)
            })
            .collect();
        ShIrradiance { order, weights, clamped: Default::default() }
    }

    /// E/π before clamping: negative where the truncated series rings.
    pub fn eval_unclamped(&self, n: Direction) -> Rgb<f64> {
        let mut y = [0.0f64; coefficient_count(MAX_ORDER)];
        eval_basis(self.order, n.x() as f64, n.y() as f64, n.z() as f64, &mut y);
        let mut e = [0.0f64; 3];
        for (w, yk) in self.weights.iter().zip(&y) {
            for ch in 0..3 {
                e[ch] += w[ch] * yk;
            }
        }
        e
    }

    /// The truncation order.
    pub fn order(&self) -> usize {
        self.order
    }
}

/// How negative the unclamped series gets over the sphere.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Negativity {
    /// Minimum luminance of E/π over the test directions (negative where it rings).
    pub min: f64,
    /// Fraction of the test directions where any channel of E/π is negative.
    pub negative_fraction: f64,
}

impl Negativity {
    /// The negative part of `values` (unclamped E/π per direction).
    pub fn of(values: impl Iterator<Item = Rgb<f64>>) -> Negativity {
        let (mut min, mut negative, mut count) = (f64::INFINITY, 0usize, 0usize);
        for e in values {
            min = min.min(0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2]);
            negative += usize::from(e.iter().any(|c| *c < 0.0));
            count += 1;
        }
        Negativity { min, negative_fraction: negative as f64 / count.max(1) as f64 }
    }
}

/// Clamps an unclamped E/π at 0 and counts the evaluation in `clamped` when it had to.
pub(crate) fn clamp_counted(e: Rgb<f64>, clamped: &std::sync::atomic::AtomicU64) -> Rgb<f32> {
    if e.iter().any(|c| *c < 0.0) {
        clamped.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }
    e.map(|c| c.max(0.0) as f32)
}

impl Irradiance for ShIrradiance {
    fn eval(&self, n: Direction) -> Rgb<f32> {
        clamp_counted(self.eval_unclamped(n), &self.clamped)
    }

    fn clamp_count(&self) -> u64 {
        self.clamped.load(std::sync::atomic::Ordering::Relaxed)
    }

    fn negativity(&self, directions: &[Direction]) -> Option<Negativity> {
        Some(Negativity::of(directions.iter().map(|d| self.eval_unclamped(*d))))
    }
}
