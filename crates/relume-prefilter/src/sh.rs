//! Real spherical harmonics, projection of a probe, and Ramamoorthi–Hanrahan's clamped-cosine
//! convolution with optional windows against ringing.
//!
//! The basis is Ramamoorthi–Hanrahan's: real, orthonormal, without the Condon–Shortley phase, so
//! Y₁₋₁ = 0.488603 y, Y₁₀ = 0.488603 z, Y₁₁ = 0.488603 x, evaluated at relume's world (x, y, z).
//! Coefficient `l(l+1) + m` holds L_lm.

use std::f64::consts::PI;

use relume_probe::Direction;

use crate::samples::PixelSource;
use crate::{Irradiance, Rgb};

/// The highest order relume projects to.
pub const MAX_ORDER: usize = 16;

/// Number of coefficients up to order `l`.
pub const fn coefficient_count(order: usize) -> usize {
    (order + 1) * (order + 1)
}

/// Evaluates every Y_lm with l ≤ `order` at the unit vector (x, y, z) into `out`, which must hold
/// at least `coefficient_count(order)` values.
pub fn eval_basis(order: usize, x: f64, y: f64, z: f64, out: &mut [f64]) {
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
                let next = ((2 * l - 1) as f64 * z * p - (l + m - 1) as f64 * p_prev) / (l - m) as f64;
                p_prev = p;
                p = next;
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

/// Â_l, the SH coefficients of the clamped cosine max(0, cos θ) times √(4π/(2l+1)), so that
/// E_lm = Â_l L_lm (Ramamoorthi & Hanrahan 2001, eq. 8–9).
pub fn clamped_cosine(l: usize) -> f64 {
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        _ if l % 2 == 1 => 0.0,
        _ => {
            let half = l / 2;
            let sign = if half % 2 == 1 { 1.0 } else { -1.0 };
            // l! / (2^l (l/2)!²)
            let mut binom = 1.0;
            for k in 1..=half {
                binom *= (half + k) as f64 / (4.0 * k as f64);
            }
            2.0 * PI * sign / ((l + 2) as f64 * (l - 1) as f64) * binom
        }
    }
}

/// A window σ_l that tapers high orders to tame ringing. `order` is the truncation L.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Window {
    /// σ_l = 1.
    #[default]
    None,
    /// σ_l = (1 + cos(π l/(L+1)))/2.
    Hann,
    /// σ_l = sinc(l/(L+1)) = sin(π l/(L+1)) / (π l/(L+1)).
    Lanczos,
    /// σ_l = exp(−2 (l/(L+1))²).
    Gauss,
}

impl Window {
    /// Every window.
    pub const ALL: [Window; 4] = [Window::None, Window::Hann, Window::Lanczos, Window::Gauss];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Window::None => "none",
            Window::Hann => "hann",
            Window::Lanczos => "lanczos",
            Window::Gauss => "gauss",
        }
    }

    /// σ_l for truncation order `order`.
    pub fn weight(self, l: usize, order: usize) -> f64 {
        let t = l as f64 / (order + 1) as f64;
        match self {
            Window::None => 1.0,
            Window::Hann => 0.5 * (1.0 + (PI * t).cos()),
            Window::Lanczos if l == 0 => 1.0,
            Window::Lanczos => (PI * t).sin() / (PI * t),
            Window::Gauss => (-2.0 * t * t).exp(),
        }
    }
}

/// Projects radiance onto the SH basis up to `order`: L_lm = Σ L_i Y_lm(d_i) Ω_i.
pub fn project(source: &PixelSource, order: usize) -> Vec<Rgb<f64>> {
    use rayon::prelude::*;
    let n = coefficient_count(order);
    let chunk = 4096;
    let partials: Vec<Vec<[f64; 3]>> = (0..source.len().div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let mut acc = vec![[0.0f64; 3]; n];
            let mut y = vec![0.0f64; n];
            for i in c * chunk..((c + 1) * chunk).min(source.len()) {
                let (d, omega, l) = (source.direction[i], source.solid_angle[i] as f64, source.radiance[i]);
                eval_basis(order, d[0] as f64, d[1] as f64, d[2] as f64, &mut y);
                for k in 0..n {
                    let w = y[k] * omega;
                    for ch in 0..3 {
                        acc[k][ch] += w * l[ch] as f64;
                    }
                }
            }
            acc
        })
        .collect();
    // Summed in chunk order, so the result does not depend on the thread count.
    let mut total = vec![[0.0f64; 3]; n];
    for p in partials {
        for k in 0..n {
            for ch in 0..3 {
                total[k][ch] += p[k][ch];
            }
        }
    }
    total
}

/// Projects a probe onto the SH basis up to `order`, straight from its pixels.
///
/// Lat-long probes take a fused path: row and column tables give each pixel's centre direction
/// and exact solid angle, orders up to 2 use the basis polynomials directly in f32, and each
/// row's sums join f64 totals. Other mappings and orders go through [`PixelSource`].
pub fn project_probe(probe: &relume_probe::Probe, order: usize) -> Result<Vec<Rgb<f64>>, crate::Error> {
    use rayon::prelude::*;
    let g = probe.geometry();
    if order > MAX_ORDER {
        return Err(crate::Error::Invalid(format!("SH order {order} is more than {MAX_ORDER}")));
    }
    if g.mapping() != relume_probe::Mapping::LatLong {
        return Ok(project(&PixelSource::from_probe(probe, 0)?, order));
    }
    let (w, h) = (g.width(), g.height());
    let rotation = probe.world_from_probe().matrix();
    let identity = rotation == glam::Mat3::IDENTITY;
    let image = probe.image();
    let n = coefficient_count(order);
    // Pixel-centre directions from (sin θ, cos θ) per row and (sin φ, cos φ) per column, with
    // each row's exact solid angle per pixel.
    let rows_t: Vec<(f32, f32, f32)> = (0..h)
        .map(|y| {
            let t = PI * (y as f64 + 0.5) / h as f64;
            let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
            (t.sin() as f32, t.cos() as f32, (2.0 * PI / w as f64 * (t0.cos() - t1.cos())) as f32)
        })
        .collect();
    let cols: Vec<(f32, f32)> = (0..w)
        .map(|x| {
            let p = 2.0 * PI * (x as f64 + 0.5) / w as f64;
            (p.sin() as f32, p.cos() as f32)
        })
        .collect();
    let rows: Vec<Vec<[f64; 3]>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let row = &image.pixels()[y * w..(y + 1) * w];
            let (st, ct, omega) = rows_t[y];
            let direction = |sp: f32, cp: f32| {
                let d = glam::Vec3::new(sp * st, ct, -cp * st);
                if identity { d } else { rotation * d }
            };
            if order <= 2 {
                let mut acc = [[0.0f32; 3]; 9];
                for (l, &(sp, cp)) in row.iter().zip(&cols) {
                    let d = direction(sp, cp);
                    let basis = basis_order2(d.x, d.y, d.z);
                    for k in 0..n {
                        let wgt = basis[k] * omega;
                        acc[k][0] += wgt * l[0];
                        acc[k][1] += wgt * l[1];
                        acc[k][2] += wgt * l[2];
                    }
                }
                return acc[..n].iter().map(|c| c.map(|v| v as f64)).collect();
            }
            let mut acc = vec![[0.0f64; 3]; n];
            let mut basis = vec![0.0f64; n];
            for (l, &(sp, cp)) in row.iter().zip(&cols) {
                let d = direction(sp, cp);
                eval_basis(order, d.x as f64, d.y as f64, d.z as f64, &mut basis);
                for k in 0..n {
                    let wgt = basis[k] * omega as f64;
                    for c in 0..3 {
                        acc[k][c] += wgt * l[c] as f64;
                    }
                }
            }
            acc
        })
        .collect();
    let mut total = vec![[0.0f64; 3]; n];
    for r in rows {
        for k in 0..n {
            for c in 0..3 {
                total[k][c] += r[k][c];
            }
        }
    }
    Ok(total)
}

/// The nine basis functions of orders 0–2 as Ramamoorthi–Hanrahan's polynomials.
fn basis_order2(x: f32, y: f32, z: f32) -> [f32; 9] {
    [
        0.282_094_8,
        0.488_602_5 * y,
        0.488_602_5 * z,
        0.488_602_5 * x,
        1.092_548_4 * x * y,
        1.092_548_4 * y * z,
        0.315_391_57 * (3.0 * z * z - 1.0),
        1.092_548_4 * x * z,
        0.546_274_2 * (x * x - y * y),
    ]
}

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

impl ShIrradiance {
    /// Evaluates the unclamped series on `directions` and reports its negative part.
    pub fn negativity(&self, directions: &[Direction]) -> Negativity {
        let mut min = f64::INFINITY;
        let mut negative = 0usize;
        for d in directions {
            let e = self.eval_unclamped(*d);
            min = min.min(0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2]);
            negative += usize::from(e.iter().any(|c| *c < 0.0));
        }
        Negativity { min, negative_fraction: negative as f64 / directions.len().max(1) as f64 }
    }
}

impl Irradiance for ShIrradiance {
    fn eval(&self, n: Direction) -> Rgb<f32> {
        let e = self.eval_unclamped(n);
        if e.iter().any(|c| *c < 0.0) {
            self.clamped.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        e.map(|c| c.max(0.0) as f32)
    }

    fn clamp_count(&self) -> u64 {
        self.clamped.load(std::sync::atomic::Ordering::Relaxed)
    }
}
