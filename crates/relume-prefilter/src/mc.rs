//! Monte Carlo irradiance: N cosine-weighted samples per normal on a rotated Hammersley set,
//! optionally combined with luminance importance sampling by the balance heuristic, optionally
//! with lookups filtered to each sample's footprint.

use relume_probe::{Direction, Mapping, Probe, Rotation, luminance};

use crate::{Error, Irradiance, Rgb};

/// How directions are drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum McSampling {
    /// Cosine-weighted over the hemisphere.
    #[default]
    Cosine,
    /// Half cosine-weighted, half by probe luminance, combined by multiple importance sampling.
    Mis,
}

impl McSampling {
    /// Report name.
    pub fn name(self) -> &'static str {
        match self {
            McSampling::Cosine => "cosine",
            McSampling::Mis => "mis",
        }
    }
}

/// How radiance is looked up for a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum McLookup {
    /// The radiance of the pixel the direction falls in.
    #[default]
    Point,
    /// From a power-preserving pyramid, at the level whose texels match the sample's footprint
    /// 1/(N·pdf), so a small sun cannot cause fireflies.
    Filtered,
}

impl McLookup {
    /// Report name.
    pub fn name(self) -> &'static str {
        match self {
            McLookup::Point => "point",
            McLookup::Filtered => "filtered",
        }
    }
}

/// Monte Carlo parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct McParams {
    /// Samples per normal.
    pub samples: usize,
    /// Direction sampling.
    pub sampling: McSampling,
    /// Radiance lookup.
    pub lookup: McLookup,
    /// Seed of the per-normal Cranley–Patterson rotation: results are deterministic.
    pub seed: u64,
}

impl Default for McParams {
    fn default() -> Self {
        McParams { samples: 256, sampling: McSampling::Cosine, lookup: McLookup::Point, seed: 0x5eed }
    }
}

/// Piecewise-constant distribution over the probe's pixels, ∝ luminance × solid angle.
struct LightDistribution {
    /// Cumulative probabilities, one per pixel (row-major; invalid pixels add nothing).
    cdf: Vec<f64>,
    /// Probability of each pixel.
    p: Vec<f32>,
}

/// The Monte Carlo evaluator.
pub struct McIrradiance {
    probe: Probe,
    params: McParams,
    light: Option<LightDistribution>,
    /// Lat-long levels of halving size, power-preserving; level 0 first.
    pyramid: Vec<Probe>,
    /// Estimates that came out negative (a probe with negative pixels) and were clamped.
    clamped: std::sync::atomic::AtomicU64,
}

/// The most samples per normal: past a million, a sample count is a typo, and the tables
/// would not gain by it.
pub const MAX_SAMPLES: usize = 1 << 20;

impl McIrradiance {
    /// Prepares sampling tables for `probe`.
    pub fn new(probe: &Probe, params: &McParams) -> Result<McIrradiance, Error> {
        if params.samples == 0 || params.samples > MAX_SAMPLES {
            return Err(Error::parameter(
                "samples",
                format!("MC needs 1 to 2^20 samples, got {}", params.samples),
            ));
        }
        let light = (params.sampling == McSampling::Mis).then(|| light_distribution(probe));
        let mut pyramid = Vec::new();
        if params.lookup == McLookup::Filtered {
            let valid = probe.geometry().validity_mask().iter().filter(|v| **v).count();
            let mut w = (((2 * valid) as f64).sqrt() as usize).next_power_of_two().clamp(8, 4096);
            while w >= 8 {
                pyramid.push(probe.resample(Mapping::LatLong, w, w / 2, Rotation::IDENTITY)?);
                w /= 2;
            }
        }
        Ok(McIrradiance {
            probe: probe.clone(),
            params: *params,
            light,
            pyramid,
            clamped: Default::default(),
        })
    }

    fn lookup(&self, wi: Direction, footprint: f32) -> Rgb<f32> {
        if self.pyramid.is_empty() {
            // The pixel's own radiance: the probe as constant patches, as the exact sum and the
            // light distribution see it. A bilinear lookup would smear a one-texel sun into
            // neighbours the light distribution does not sample.
            let local = wi.rotated(&self.probe.world_from_probe().inverse());
            let (x, y) = self.probe.geometry().pixel_of(local);
            if self.probe.geometry().is_valid(x, y) {
                return self.probe.image().get(x, y);
            }
            // A ball's rim sliver holds no radiance: read the valid texels beside it.
            return self.probe.radiance(wi);
        }
        // Level λ where a texel's solid angle matches the footprint: texels grow 4× a level.
        let base = self.pyramid[0].geometry().density_toward(wi).max(1e-30);
        let lambda = (0.5 * (footprint / base).max(1.0).log2()).min((self.pyramid.len() - 1) as f32);
        let lo = lambda.floor() as usize;
        let t = lambda - lo as f32;
        let a = self.pyramid[lo].radiance(wi);
        if t <= 0.0 || lo + 1 >= self.pyramid.len() {
            return a;
        }
        let b = self.pyramid[lo + 1].radiance(wi);
        [0, 1, 2].map(|c| a[c] + (b[c] - a[c]) * t)
    }
}

fn light_distribution(probe: &Probe) -> LightDistribution {
    let g = probe.geometry();
    let w = g.width();
    let omegas = g.shared_solid_angles();
    let mut weights: Vec<f64> = probe
        .image()
        .pixels()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if g.is_valid(i % w, i / w) { (luminance(*p).max(0.0) as f64) * omegas.at_index(i) } else { 0.0 }
        })
        .collect();
    let total: f64 = weights.iter().sum();
    if total <= 0.0 {
        // A black probe: fall back to uniform over solid angle so the tables stay valid.
        for (i, v) in weights.iter_mut().enumerate() {
            *v = if g.is_valid(i % w, i / w) { omegas.at_index(i) } else { 0.0 };
        }
    }
    let total: f64 = weights.iter().sum::<f64>().max(1e-300);
    let mut acc = 0.0;
    let mut cdf = Vec::with_capacity(weights.len());
    let mut p = Vec::with_capacity(weights.len());
    for v in weights {
        acc += v / total;
        cdf.push(acc);
        p.push((v / total) as f32);
    }
    LightDistribution { cdf, p }
}

/// SplitMix64: a fixed, well-mixed hash for per-normal seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn unit(bits: u64) -> f64 {
    (bits >> 11) as f64 / (1u64 << 53) as f64
}

/// Point k of n on the Hammersley set, rotated by `shift` (Cranley–Patterson).
fn hammersley(k: usize, n: usize, shift: (f64, f64)) -> (f64, f64) {
    let u = (k as f64 + 0.5) / n as f64 + shift.0;
    let v = (k as u32).reverse_bits() as f64 / 4_294_967_296.0 + shift.1;
    (u.fract(), v.fract())
}

/// An orthonormal basis around `n` (Duff et al. 2017).
fn frame(n: Direction) -> (glam::Vec3, glam::Vec3, glam::Vec3) {
    let n = n.vec();
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        glam::Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        glam::Vec3::new(b, sign + n.y * n.y * a, -n.y),
        n,
    )
}

impl Irradiance for McIrradiance {
    fn eval(&self, n: Direction) -> Rgb<f32> {
        let (t, b, nn) = frame(n);
        let bits = n.vec().to_array().iter().fold(self.params.seed, |h, c| mix(h ^ c.to_bits() as u64));
        let shift = (unit(mix(bits)), unit(mix(bits ^ 0xabc)));
        let total = self.params.samples;
        let (n_cos, n_light) = match &self.light {
            Some(_) => (total.div_ceil(2), total / 2),
            None => (total, 0),
        };
        let g = self.probe.geometry();
        let local_from_world = self.probe.world_from_probe().inverse();
        let light_pdf = |wi: Direction| -> f64 {
            let Some(light) = &self.light else { return 0.0 };
            let local = wi.rotated(&local_from_world);
            let (x, y) = g.pixel_of(local);
            light.p[y * g.width() + x] as f64 / g.density_toward(local).max(1e-30) as f64
        };
        // One sample's share L cos / (N_c p_cos + N_l p_light) of the balance-heuristic sum. It
        // stands for a solid angle of 1/(N·pdf_avg) = 1/pdf, which sizes a filtered lookup.
        let add = |acc: &mut [f64; 3], wi: Direction, cos: f64, pdf: f64| {
            let l = self.lookup(wi, pdf.recip() as f32);
            for c in 0..3 {
                acc[c] += l[c] as f64 * cos / pdf;
            }
        };
        let mut acc = [0.0f64; 3];
        for k in 0..n_cos {
            let (u, v) = hammersley(k, n_cos, shift);
            let r = u.sqrt() as f32;
            let phi = (2.0 * std::f64::consts::PI * v) as f32;
            let z = (1.0 - u).max(0.0).sqrt() as f32;
            let Some(wi) = Direction::new(t * (r * phi.cos()) + b * (r * phi.sin()) + nn * z) else {
                continue;
            };
            let pdf_cos = z as f64 / std::f64::consts::PI;
            let pdf = n_cos as f64 * pdf_cos + n_light as f64 * light_pdf(wi);
            if pdf <= 0.0 {
                continue;
            }
            add(&mut acc, wi, z as f64, pdf);
        }
        if let Some(light) = &self.light {
            let shift = (unit(mix(bits ^ 0x1234)), unit(mix(bits ^ 0x5678)));
            for k in 0..n_light {
                let (u, v) = hammersley(k, n_light, shift);
                let i = light.cdf.partition_point(|&c| c < u).min(light.cdf.len() - 1);
                let (x, y) = (i % g.width(), i / g.width());
                // A uniform point of the pixel square: its pdf is p_i / (dΩ/dA) there.
                let (px, py) =
                    (x as f32 + v as f32, y as f32 + ((k as f32 * 0.618_034 + shift.0 as f32).fract()));
                let Some((local, density)) = g.direction_and_density(px, py) else { continue };
                let wi = local.rotated(&self.probe.world_from_probe());
                let cos = wi.dot(n);
                if cos <= 0.0 {
                    continue;
                }
                let pdf_light = light.p[i] as f64 / density.max(1e-30) as f64;
                let pdf = n_cos as f64 * cos as f64 / std::f64::consts::PI + n_light as f64 * pdf_light;
                if pdf <= 0.0 {
                    continue;
                }
                add(&mut acc, wi, cos as f64, pdf);
            }
        }
        // The estimator gives E = ∫ L cos over the raw radiance; report E/π.
        crate::sh::clamp_counted(acc.map(|e| e / std::f64::consts::PI), &self.clamped)
    }

    fn clamp_count(&self) -> u64 {
        self.clamped.load(std::sync::atomic::Ordering::Relaxed)
    }
}
