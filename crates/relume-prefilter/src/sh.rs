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
    use relume_probe::par::prelude::*;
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
                accumulate(&mut acc, &y, omega, l);
            }
            acc
        })
        .collect();
    sum_in_order(partials, n)
}

/// acc_k += basis_k · weight · L for every coefficient k.
fn accumulate(acc: &mut [Rgb<f64>], basis: &[f64], weight: f64, l: Rgb<f32>) {
    for (a, y) in acc.iter_mut().zip(basis) {
        let w = y * weight;
        for ch in 0..3 {
            a[ch] += w * l[ch] as f64;
        }
    }
}

/// Sums per-chunk coefficients in chunk order, so the result does not depend on the thread count.
fn sum_in_order(partials: Vec<Vec<Rgb<f64>>>, n: usize) -> Vec<Rgb<f64>> {
    let mut total = vec![[0.0f64; 3]; n];
    for p in partials {
        for (t, v) in total.iter_mut().zip(&p) {
            for ch in 0..3 {
                t[ch] += v[ch];
            }
        }
    }
    total
}

/// Projects a probe onto the SH basis up to `order`, straight from its pixels.
///
/// Lat-long probes at order ≤ 2 are projected exactly: every basis function of order ≤ 2 is a
/// polynomial of degree ≤ 2 in (x, y, z), and each pixel's integrals of 1, l and l lᵀ over its
/// θ and φ ranges have closed forms. The sums Σ L·Ω, Σ L·V and Σ L·M are rotated into the world
/// once at the end (V → R V, M → R M Rᵀ). Higher orders use pixel-centre directions with exact
/// solid angles (an O(h²) midpoint rule); other mappings go through [`PixelSource`].
pub fn project_probe(probe: &relume_probe::Probe, order: usize) -> Result<Vec<Rgb<f64>>, crate::Error> {
    use relume_probe::par::prelude::*;
    let g = probe.geometry();
    if order > MAX_ORDER {
        return Err(crate::Error::Invalid(format!("SH order {order} is more than {MAX_ORDER}")));
    }
    if g.mapping() != relume_probe::Mapping::LatLong {
        return Ok(project(&PixelSource::from_probe(probe, 0)?, order));
    }
    let (w, h) = (g.width(), g.height());
    let image = probe.image();
    if order <= 2 {
        return Ok(moments_to_sh(&latlong_moments(probe), probe.world_from_probe().matrix(), order));
    }
    let rotation = probe.world_from_probe().matrix();
    let identity = rotation == glam::Mat3::IDENTITY;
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
            let mut acc = vec![[0.0f64; 3]; n];
            let mut basis = vec![0.0f64; n];
            for (l, &(sp, cp)) in row.iter().zip(&cols) {
                let mut d = glam::Vec3::new(sp * st, ct, -cp * st);
                if !identity {
                    d = rotation * d;
                }
                eval_basis(order, d.x as f64, d.y as f64, d.z as f64, &mut basis);
                accumulate(&mut acc, &basis, omega as f64, *l);
            }
            acc
        })
        .collect();
    Ok(sum_in_order(rows, n))
}

/// Radiance-weighted moments of a probe, per channel, in its own frame: Σ L·Ω, Σ L·V with
/// V = ∫ l dΩ, and Σ L·M with M = ∫ l lᵀ dΩ stored as xx, yy, zz, xy, yz, xz.
type Moments = [[f64; 10]; 3];

fn latlong_moments(probe: &relume_probe::Probe) -> Moments {
    use relume_probe::par::prelude::*;
    let g = probe.geometry();
    let (w, h) = (g.width(), g.height());
    let image = probe.image();
    // Row integrals with the sin θ of dΩ: ∫ sin θ, ∫ sin²θ, ∫ cos θ sin θ, ∫ sin³θ, ∫ cos²θ sin θ,
    // ∫ sin²θ cos θ.
    let rows: Vec<[f32; 6]> = (0..h)
        .map(|y| {
            let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
            let at = |t: f64| {
                let (s, c) = t.sin_cos();
                [-c, 0.5 * (t - s * c), 0.5 * s * s, -c + c * c * c / 3.0, -c * c * c / 3.0, s * s * s / 3.0]
            };
            let (a, b) = (at(t0), at(t1));
            [0, 1, 2, 3, 4, 5].map(|k| (b[k] - a[k]) as f32)
        })
        .collect();
    // Column integrals: Δφ, ∫ sin φ, ∫ cos φ, ∫ sin²φ, ∫ cos²φ, ∫ sin φ cos φ.
    let cols: Vec<[f32; 6]> = (0..w)
        .map(|x| {
            let (p0, p1) = (2.0 * PI * x as f64 / w as f64, 2.0 * PI * (x + 1) as f64 / w as f64);
            let at = |p: f64| {
                let (s, c) = p.sin_cos();
                [p, -c, s, 0.5 * p - 0.5 * s * c, 0.5 * p + 0.5 * s * c, 0.5 * s * s]
            };
            let (a, b) = (at(p0), at(p1));
            [0, 1, 2, 3, 4, 5].map(|k| (b[k] - a[k]) as f32)
        })
        .collect();
    let per_row: Vec<Moments> = (0..h)
        .into_par_iter()
        .map(|y| {
            let [r0, rs2, rc, rs3, rc2s, rs2c] = rows[y];
            let mut acc = [[0.0f32; 10]; 3];
            for (l, &[c0, cs, cc, css, ccc, csc]) in image.pixels()[y * w..(y + 1) * w].iter().zip(&cols) {
                // x = sin φ sin θ, y = cos θ, z = −cos φ sin θ.
                let m = [
                    r0 * c0,
                    rs2 * cs,
                    rc * c0,
                    -rs2 * cc,
                    rs3 * css,
                    rc2s * c0,
                    rs3 * ccc,
                    rs2c * cs,
                    -rs2c * cc,
                    -rs3 * csc,
                ];
                for c in 0..3 {
                    for k in 0..10 {
                        acc[c][k] += l[c] * m[k];
                    }
                }
            }
            acc.map(|a| a.map(|v| v as f64))
        })
        .collect();
    let mut total = [[0.0f64; 10]; 3];
    for r in per_row {
        for c in 0..3 {
            for k in 0..10 {
                total[c][k] += r[c][k];
            }
        }
    }
    total
}

/// The SH coefficients of order ≤ 2 from moments in the probe's frame, rotated into the world.
fn moments_to_sh(m: &Moments, rotation: glam::Mat3, order: usize) -> Vec<Rgb<f64>> {
    let r = glam::DMat3::from_cols(
        rotation.x_axis.as_dvec3(),
        rotation.y_axis.as_dvec3(),
        rotation.z_axis.as_dvec3(),
    );
    let mut out = vec![[0.0f64; 3]; coefficient_count(order)];
    for c in 0..3 {
        let [s0, vx, vy, vz, xx, yy, zz, xy, yz, xz] = m[c];
        let v = r * glam::DVec3::new(vx, vy, vz);
        let local = glam::DMat3::from_cols_array(&[xx, xy, xz, xy, yy, yz, xz, yz, zz]);
        let world = r * local * r.transpose();
        let (wxx, wyy, wzz) = (world.x_axis.x, world.y_axis.y, world.z_axis.z);
        let (wxy, wyz, wxz) = (world.y_axis.x, world.z_axis.y, world.z_axis.x);
        let values = [
            0.282_094_791_773_878_1 * s0,
            0.488_602_511_902_919_9 * v.y,
            0.488_602_511_902_919_9 * v.z,
            0.488_602_511_902_919_9 * v.x,
            1.092_548_430_592_079_2 * wxy,
            1.092_548_430_592_079_2 * wyz,
            0.315_391_565_252_52 * (3.0 * wzz - s0),
            1.092_548_430_592_079_2 * wxz,
            0.546_274_215_296_039_6 * (wxx - wyy),
        ];
        for (k, o) in out.iter_mut().enumerate() {
            o[c] = values[k];
        }
    }
    out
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
