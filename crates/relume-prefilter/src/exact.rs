//! The reference: brute-force quadrature over every probe pixel with its exact solid angle.

use relume_probe::{Direction, Probe};

use crate::samples::PixelSource;
use crate::{Error, Irradiance, Rgb};

/// E/π(n) = (1/π) Σ_i L_i max(0, n·V_i), with V_i the pixel's vector solid angle.
pub struct ExactIrradiance {
    source: PixelSource,
    /// The sources' radiance, one array per channel.
    channels: [Vec<f32>; 3],
}

/// Sources summed in f32 lanes before each block total joins an f64 sum: 8 lanes vectorise,
/// and blocks of 1024 keep the rounding error near 1e-7 for a million pixels.
const LANES: usize = 8;
const BLOCK: usize = 1024;

impl ExactIrradiance {
    /// The exact evaluator over the probe averaged down by 2^`level` (0: every pixel).
    pub fn new(probe: &Probe, level: u32) -> Result<ExactIrradiance, Error> {
        Ok(ExactIrradiance::from_source(PixelSource::from_probe(probe, level)?))
    }

    /// The exact evaluator over given sources.
    pub fn from_source(source: PixelSource) -> ExactIrradiance {
        let channels = [0, 1, 2].map(|c| source.radiance.iter().map(|l| l[c]).collect());
        ExactIrradiance { source, channels }
    }

    /// Σ L_i max(0, n·V_i) per channel: E, not E/π.
    pub(crate) fn sum(&self, n: Direction) -> Rgb<f64> {
        let [vx, vy, vz] = &self.source.vector;
        let [r, g, b] = &self.channels;
        sum_channels(vx, vy, vz, [r, g, b], n.vec().to_array())
    }

    /// The sources it sums.
    pub fn source(&self) -> &PixelSource {
        &self.source
    }
}

/// Σ L_i max(0, n·V_i) per channel over structure-of-arrays sources, so that every load is
/// contiguous and the inner loop vectorises.
fn sum_channels(vx: &[f32], vy: &[f32], vz: &[f32], radiance: [&[f32]; 3], n: [f32; 3]) -> Rgb<f64> {
    let mut total = [0.0f64; 3];
    let len = vx.len().min(vy.len()).min(vz.len()).min(radiance.iter().map(|r| r.len()).min().unwrap_or(0));
    let mut start = 0;
    while start < len {
        let end = (start + BLOCK).min(len);
        let mut acc = [[0.0f32; LANES]; 3];
        let (bx, by, bz) = (&vx[start..end], &vy[start..end], &vz[start..end]);
        let (br, bg, bb) = (&radiance[0][start..end], &radiance[1][start..end], &radiance[2][start..end]);
        let full = bx.len() / LANES * LANES;
        for i in (0..full).step_by(LANES) {
            for k in 0..LANES {
                let t = (n[0] * bx[i + k] + n[1] * by[i + k] + n[2] * bz[i + k]).max(0.0);
                acc[0][k] += t * br[i + k];
                acc[1][k] += t * bg[i + k];
                acc[2][k] += t * bb[i + k];
            }
        }
        for i in full..bx.len() {
            let t = (n[0] * bx[i] + n[1] * by[i] + n[2] * bz[i]).max(0.0);
            acc[0][0] += t * br[i];
            acc[1][0] += t * bg[i];
            acc[2][0] += t * bb[i];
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
        self.sum(n).map(|e| (e / std::f64::consts::PI) as f32)
    }
}
