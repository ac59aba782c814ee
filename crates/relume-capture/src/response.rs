//! The camera's response: the linear light each code stands for, per channel. Known curves
//! (sRGB, linear) or Debevec and Malik's (1997) recovery from the bracket itself.

use relume_probe::color::srgb_to_linear;
use relume_probe::{Error, ErrorKind, Result};

/// Where a response came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum Origin {
    /// The sRGB transfer curve.
    Srgb,
    /// Codes proportional to light (a raw converter's TIFF).
    Linear,
    /// Solved from a bracket by Debevec–Malik.
    Recovered,
}

/// The inverse camera response f⁻¹: one linear value per code and channel, rising. sRGB and
/// linear curves put the largest code at 1; a recovered one matches sRGB at the middle code.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Response {
    /// Bits per code the curve is for.
    pub bits: u8,
    /// Where it came from.
    pub origin: Origin,
    /// The smoothness weight λ it was recovered with, if recovered.
    pub lambda: Option<f64>,
    /// `2^bits` linear values per channel, R, G, B.
    pub curves: [Vec<f32>; 3],
}

impl Response {
    /// The sRGB curve for `bits`-bit codes.
    pub fn srgb(bits: u8) -> Response {
        let max = code_count(bits) - 1;
        let curve: Vec<f32> = (0..=max).map(|z| srgb_to_linear(z as f32 / max as f32)).collect();
        Response { bits, origin: Origin::Srgb, lambda: None, curves: [curve.clone(), curve.clone(), curve] }
    }

    /// Codes proportional to light.
    pub fn linear(bits: u8) -> Response {
        let max = code_count(bits) - 1;
        let curve: Vec<f32> = (0..=max).map(|z| z as f32 / max as f32).collect();
        Response { bits, origin: Origin::Linear, lambda: None, curves: [curve.clone(), curve.clone(), curve] }
    }

    /// The linear value of `code` in channel `c`.
    pub fn value(&self, c: usize, code: u16) -> f32 {
        self.curves[c][code as usize]
    }

    /// Refuses a curve that is not for `bits`-bit codes, not rising or not finite: a file
    /// written for another camera mode, or edited by hand.
    pub fn check(&self, bits: u8, what: &str) -> Result<()> {
        if self.bits != bits {
            return Err(Error::new(
                what,
                ErrorKind::WrongShape,
                format!("the response is for {}-bit codes; these photos are {bits}-bit", self.bits),
            ));
        }
        let n = code_count(bits);
        for curve in &self.curves {
            if curve.len() != n {
                return Err(Error::invalid(what, format!("a curve has {} values, not {n}", curve.len())));
            }
            if curve.iter().any(|v| !v.is_finite() || *v < 0.0) || curve.windows(2).any(|w| w[1] < w[0]) {
                return Err(Error::invalid(what, "a curve is negative, not finite, or falls"));
            }
        }
        Ok(())
    }
}

/// Codes of a depth: 256 or 65536.
pub fn code_count(bits: u8) -> usize {
    1usize << bits
}

/// Debevec–Malik's hat weight: 0 at both ends of the code range, highest in the middle.
pub fn hat(z: u16, max: u16) -> f32 {
    let z = f32::from(z);
    let m = f32::from(max);
    z.min(m - z).max(0.0)
}

/// The default smoothness weight λ, in units of the hat weight. The smoothness term (see
/// [`recover`]) is zero on any gamma curve, so a heavy weight costs a camera's curve little and
/// holds down the error the photos cannot see. On the capture test's brackets, 100 recovers the
/// response within 0.5% from lossless photos, where 10 leaves 2.6% and 1000 2.1%.
pub const DEFAULT_LAMBDA: f64 = 100.0;

/// Recovers an 8-bit response from `samples`: for each chosen patch of pixels, its mean codes
/// in every photo (`samples[i][j]`, channel by channel), with each photo's relative exposure.
/// Solves Debevec–Malik's least squares for g = ln f⁻¹ per channel. A mean code between two
/// codes constrains both, by linear interpolation, so that averaging a patch lowers the noise
/// below one code. The patches' unknown log radiances couple with g only and are eliminated,
/// so that the system stays 256×256 however many patches are sampled.
///
/// The smoothness term differs from theirs: it penalises g's bend against ln z (g″ + g′/z,
/// which is zero for any gamma curve g = γ ln z + c), not g″. Where the exposures are evenly
/// spaced in log, the photos cannot tell g from g plus any wave periodic in ln f⁻¹ with that
/// spacing: it moves into the patches' radiances. Against g″ such a wave costs little, so noise
/// grows it (to 17% at 1.5 codes of noise on the capture test, 0.5% here), and g″ also fights
/// a gamma curve's own steep bend at dark codes.
pub fn recover(samples: &[Vec<[f32; 3]>], exposures: &[f64], lambda: f64) -> Result<Response> {
    let photos = exposures.len();
    if samples.len() < 2 || samples.iter().any(|s| s.len() != photos) {
        return Err(Error::invalid("response", "need at least two sampled pixels, each seen in every photo"));
    }
    if !(lambda.is_finite() && lambda > 0.0) {
        return Err(Error::parameter(
            "lambda",
            format!("λ = {lambda}: the smoothness weight must be positive"),
        ));
    }
    let log_t: Vec<f64> = exposures.iter().map(|t| t.ln()).collect();
    let mut curves: [Vec<f32>; 3] = Default::default();
    for c in 0..3 {
        let codes: Vec<Vec<f32>> = samples.iter().map(|s| s.iter().map(|p| p[c]).collect()).collect();
        let g = solve_channel(&codes, &log_t, lambda).ok_or_else(|| {
            Error::new("response", ErrorKind::Underdetermined, "the bracket does not determine a response")
        })?;
        curves[c] = to_curve(&g);
    }
    Ok(Response { bits: 8, origin: Origin::Recovered, lambda: Some(lambda), curves })
}

/// The hat weight at a fractional code.
fn hat_at(z: f32) -> f64 {
    f64::from(z.min(255.0 - z).max(0.0))
}

/// g(0..=255) for one channel: the normal equations of Debevec–Malik's system, with the
/// patches' log radiances eliminated by their Schur complement.
fn solve_channel(codes: &[Vec<f32>], log_t: &[f64], lambda: f64) -> Option<Vec<f64>> {
    const N: usize = 256;
    let mut a = vec![0.0f64; N * N];
    let mut b = vec![0.0f64; N];
    for patch in codes {
        // Rows w(z)(g(z) − ln E − ln t), g(z) interpolated: accumulate the g block, and
        // eliminate ln E.
        let (mut d, mut e_rhs) = (0.0, 0.0);
        let mut cross: Vec<(usize, f64)> = Vec::with_capacity(2 * patch.len());
        for (j, &z) in patch.iter().enumerate() {
            let w = hat_at(z);
            if w == 0.0 {
                continue;
            }
            let z0 = (z.floor() as usize).min(N - 2);
            let f = f64::from(z) - z0 as f64;
            let row = [(z0, w * (1.0 - f)), (z0 + 1, w * f)];
            for &(i, ci) in &row {
                for &(k, ck) in &row {
                    a[i * N + k] += ci * ck;
                }
                b[i] += ci * w * log_t[j];
                match cross.iter_mut().find(|(k, _)| *k == i) {
                    Some((_, v)) => *v -= ci * w,
                    None => cross.push((i, -ci * w)),
                }
            }
            d += w * w;
            e_rhs -= w * w * log_t[j];
        }
        if d == 0.0 {
            continue;
        }
        for &(z1, c1) in &cross {
            b[z1] -= c1 * e_rhs / d;
            for &(z2, c2) in &cross {
                a[z1 * N + z2] -= c1 * c2 / d;
            }
        }
    }
    // g(128) = 0 fixes the free constant.
    a[128 * N + 128] += 1.0;
    for z in 1..N - 1 {
        // g(z−1) − 2g(z) + g(z+1) + (g(z+1) − g(z−1))/2z: the bend against ln z, over z².
        let s = lambda * f64::from(hat(z as u16, 255));
        let slope = 1.0 / (2.0 * z as f64);
        let row = [(z - 1, s * (1.0 - slope)), (z, -2.0 * s), (z + 1, s * (1.0 + slope))];
        for &(i, vi) in &row {
            for &(j, vj) in &row {
                a[i * N + j] += vi * vj;
            }
        }
    }
    cholesky_solve(&mut a, &mut b, N).then_some(b)
}

/// Solves `a x = b` in place for a symmetric positive definite `a` (n×n, row-major); false if
/// it is not positive definite.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut diag = a[j * n + j];
        for k in 0..j {
            diag -= a[j * n + k] * a[j * n + k];
        }
        if diag.is_nan() || diag <= 0.0 {
            return false;
        }
        let l = diag.sqrt();
        a[j * n + j] = l;
        for i in j + 1..n {
            let mut v = a[i * n + j];
            for k in 0..j {
                v -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = v / l;
        }
    }
    for i in 0..n {
        let mut v = b[i];
        for k in 0..i {
            v -= a[i * n + k] * b[k];
        }
        b[i] = v / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut v = b[i];
        for k in i + 1..n {
            v -= a[k * n + i] * b[k];
        }
        b[i] = v / a[i * n + i];
    }
    true
}

/// exp(g), made rising (noise at the ends can dip) and scaled so that the middle code has the
/// sRGB curve's value there: Debevec–Malik fix each channel only up to a scale, and the middle
/// codes are where every photo constrains g best. A grey the camera records as mid-grey in all
/// three channels stays grey.
fn to_curve(g: &[f64]) -> Vec<f32> {
    let mut curve: Vec<f64> = g.iter().map(|v| v.exp()).collect();
    for z in 1..curve.len() {
        curve[z] = curve[z].max(curve[z - 1]);
    }
    let mid = curve.len() / 2;
    let scale = f64::from(srgb_to_linear(mid as f32 / (curve.len() - 1) as f32)) / curve[mid];
    curve.iter().map(|v| (v * scale) as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_small_system() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, &mut b, 2));
        assert!((b[0] - 0.5).abs() < 1e-12 && b[1].abs() < 1e-12);
        assert!(!cholesky_solve(&mut [1.0, 2.0, 2.0, 1.0], &mut [0.0, 0.0], 2));
    }

    #[test]
    fn a_response_file_for_another_depth_is_refused() {
        let r = Response::srgb(8);
        assert_eq!(r.check(16, "r.json").unwrap_err().kind(), ErrorKind::WrongShape);
        assert!(r.check(8, "r.json").is_ok());
        let mut falling = Response::linear(8);
        falling.curves[1][40] = 0.9;
        assert!(falling.check(8, "r.json").is_err());
    }
}
