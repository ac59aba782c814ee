//! Real spherical harmonics, projection of a probe, and Ramamoorthi–Hanrahan's clamped-cosine
//! convolution with optional windows against ringing.
//!
//! The basis is Ramamoorthi–Hanrahan's: real, orthonormal, without the Condon–Shortley phase, so
//! Y₁₋₁ = 0.488603 y, Y₁₀ = 0.488603 z, Y₁₁ = 0.488603 x, evaluated at relume's world (x, y, z).
//! Coefficient `l(l+1) + m` holds L_lm.

mod eval;
mod kernel;
mod project;

use std::f64::consts::PI;

pub(crate) use self::eval::clamp_counted;
pub use self::eval::{Negativity, ShIrradiance};
pub use self::kernel::{Window, clamped_cosine};
pub use self::project::{project, project_probe};

/// The highest order relume projects to.
pub const MAX_ORDER: usize = 16;

/// Number of coefficients up to order `l`.
pub const fn coefficient_count(order: usize) -> usize {
    (order + 1) * (order + 1)
}

/// Evaluates every Y_lm with l ≤ `order` at the unit vector (x, y, z) into `out`, which must hold
/// at least `coefficient_count(order)` values.
pub fn eval_basis(order: usize, x: f64, y: f64, z: f64, out: &mut [f64]) {
    // Orders ≤ 2 are written out: the recurrence's loops and branches cost more than these
    // nine products, and every projection `auto` makes starts at order 2. A higher order takes
    // the same nine values, so that a lower order's values are the start of a higher one's,
    // bit for bit.
    let low = low_order_basis(x, y, z);
    let n = coefficient_count(order.min(2));
    out[..n].copy_from_slice(&low[..n]);
    if order <= 2 {
        return;
    }
    // Scaled Legendre functions P̃_l^m = P_l^m / (1 − z²)^{m/2} (no Condon–Shortley phase), and
    // r^m cos mφ, r^m sin mφ by complex multiplication, so no trigonometry is needed.
    let mut c = [0.0f64; MAX_ORDER + 1];
    let mut s = [0.0f64; MAX_ORDER + 1];
    c[0] = 1.0;
    for m in 1..=order {
        c[m] = x * c[m - 1] - y * s[m - 1];
        s[m] = x * s[m - 1] + y * c[m - 1];
    }
    let k = normalisations();
    let mut pmm = 1.0;
    for m in 0..=order {
        // P̃_m^m = (2m − 1)!!, built up across m.
        if m > 0 {
            pmm *= (2 * m - 1) as f64;
        }
        let mut p_prev = 0.0;
        let mut p = pmm;
        for l in m..=order {
            if l == m + 1 {
                p_prev = p;
                p = z * (2 * m + 1) as f64 * pmm;
            } else if l > m + 1 {
                let next = ((2 * l - 1) as f64 * z * p - (l + m - 1) as f64 * p_prev) * RECIPROCALS[l - m];
                p_prev = p;
                p = next;
            }
            if l <= 2 {
                continue;
            }
            let klm = k[l * (MAX_ORDER + 1) + m];
            if m == 0 {
                out[l * (l + 1)] = klm * p;
            } else {
                out[l * (l + 1) + m] = klm * p * c[m];
                out[l * (l + 1) - m] = klm * p * s[m];
            }
        }
    }
}

/// Ramamoorthi and Hanrahan's factors of the functions with l ≤ 2 (2001, eq. 3): √(1/4π),
/// √(3/4π), √(15/4π) for the products xy, yz, xz, √(5/16π) for 3z² − 1 and √(15/16π) for
/// x² − y².
pub(crate) const K0: f64 = 0.282_094_791_773_878_14;
pub(crate) const K1: f64 = 0.488_602_511_902_919_9;
pub(crate) const K2: f64 = 1.092_548_430_592_079_2;
pub(crate) const K20: f64 = 0.315_391_565_252_520_05;
pub(crate) const K22: f64 = 0.546_274_215_296_039_6;

/// Y_lm for l ≤ 2 as Ramamoorthi and Hanrahan write them.
fn low_order_basis(x: f64, y: f64, z: f64) -> [f64; 9] {
    [
        K0,
        K1 * y,
        K1 * z,
        K1 * x,
        K2 * x * y,
        K2 * y * z,
        K20 * (3.0 * z * z - 1.0),
        K2 * x * z,
        K22 * (x * x - y * y),
    ]
}

/// 1/k for k ≤ [`MAX_ORDER`]: the recurrence multiplies by them, as a division in its inner
/// loop cost more than the rest of it.
const RECIPROCALS: [f64; MAX_ORDER + 1] = {
    let mut t = [0.0; MAX_ORDER + 1];
    let mut k = 1;
    while k <= MAX_ORDER {
        t[k] = 1.0 / k as f64;
        k += 1;
    }
    t
};

/// K_lm for every l, m ≤ [`MAX_ORDER`], with the √2 of the real m ≠ 0 functions folded in.
fn normalisations() -> &'static [f64] {
    static TABLE: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = vec![0.0; (MAX_ORDER + 1) * (MAX_ORDER + 1)];
        for l in 0..=MAX_ORDER {
            for m in 0..=l {
                let root2 = if m == 0 { 1.0 } else { std::f64::consts::SQRT_2 };
                t[l * (MAX_ORDER + 1) + m] = root2 * normalisation(l, m);
            }
        }
        t
    })
}

/// K_lm = √((2l + 1)/(4π) · (l − m)!/(l + m)!).
fn normalisation(l: usize, m: usize) -> f64 {
    let mut ratio = 1.0;
    for k in (l - m + 1)..=(l + m) {
        ratio /= k as f64;
    }
    ((2 * l + 1) as f64 / (4.0 * PI) * ratio).sqrt()
}
