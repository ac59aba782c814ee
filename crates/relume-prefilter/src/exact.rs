//! The reference: brute-force quadrature over every probe pixel with its exact solid angle.

use relume_probe::{Direction, Probe};

use crate::samples::PixelSource;
use crate::{Error, Irradiance, Rgb};

/// E/π(n) = (1/π) Σ_i L_i max(0, n·V_i), with V_i the pixel's vector solid angle.
pub struct ExactIrradiance {
    source: PixelSource,
}

/// Sources summed in f32 lanes before each block total joins an f64 sum: 8 lanes vectorise,
/// and blocks of 1024 keep the rounding error near 1e-7 for a million pixels.
const LANES: usize = 8;
const BLOCK: usize = 1024;

impl ExactIrradiance {
    /// The exact evaluator over the probe averaged down by 2^`level` (0: every pixel).
    pub fn new(probe: &Probe, level: u32) -> Result<ExactIrradiance, Error> {
        Ok(ExactIrradiance { source: PixelSource::from_probe(probe, level)? })
    }

    /// The exact evaluator over given sources.
    pub fn from_source(source: PixelSource) -> ExactIrradiance {
        ExactIrradiance { source }
    }

    /// The sources it sums.
    pub fn source(&self) -> &PixelSource {
        &self.source
    }
}

/// Σ L_i max(0, n·V_i) over `source`, per channel.
pub(crate) fn sum_clamped_cosine(source: &PixelSource, n: [f32; 3]) -> Rgb<f64> {
    let [vx, vy, vz] = &source.vector;
    let radiance = &source.radiance;
    let mut total = [0.0f64; 3];
    let len = radiance.len();
    let mut start = 0;
    while start < len {
        let end = (start + BLOCK).min(len);
        let mut acc = [[0.0f32; LANES]; 3];
        let (bx, by, bz, bl) = (&vx[start..end], &vy[start..end], &vz[start..end], &radiance[start..end]);
        let full = bl.len() / LANES * LANES;
        for i in (0..full).step_by(LANES) {
            for k in 0..LANES {
                let t = (n[0] * bx[i + k] + n[1] * by[i + k] + n[2] * bz[i + k]).max(0.0);
                let l = bl[i + k];
                acc[0][k] += t * l[0];
                acc[1][k] += t * l[1];
                acc[2][k] += t * l[2];
            }
        }
        for i in full..bl.len() {
            let t = (n[0] * bx[i] + n[1] * by[i] + n[2] * bz[i]).max(0.0);
            for c in 0..3 {
                acc[c][0] += t * bl[i][c];
            }
        }
        for c in 0..3 {
            total[c] += acc[c].iter().map(|&v| v as f64).sum::<f64>();
        }
        start = end;
    }
    total
}

impl Irradiance for ExactIrradiance {
    fn eval(&self, n: Direction) -> Rgb<f32> {
        sum_clamped_cosine(&self.source, n.vec().to_array()).map(|e| (e / std::f64::consts::PI) as f32)
    }
}
