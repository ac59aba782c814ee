//! The per-texel solve: ρ = (L − Le) / (E/π), with every reason a texel cannot be trusted.

use relume_prefilter::{Irradiance, Rgb, Window, sh_from_probe};
use relume_probe::par::prelude::*;
use relume_probe::{Direction, HdrImage, Probe, luminance};
use relume_raster::{NO_TRIANGLE, UvRaster};

use crate::Error;

/// Why a texel holds the value it does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TexelStatus {
    /// No triangle covers the texel.
    Empty,
    /// Solved and trusted.
    Valid,
    /// E/π is under the floor in some channel: dividing would amplify noise without bound.
    BelowFloor,
    /// The capture clipped: the radiance is a lower bound, not a measurement.
    Clipped,
    /// The interpolated normal vanished (opposite normals averaged out).
    NoNormal,
}

/// The captured texture and what is known about it, all the raster's size.
#[derive(Clone, Copy, Debug)]
pub struct Captured<'a> {
    /// Radiance L, linear, in probe units.
    pub radiance: &'a HdrImage,
    /// Emitted radiance Le, subtracted before dividing.
    pub emission: Option<&'a HdrImage>,
    /// Texels whose capture clipped (an LDR channel at its maximum).
    pub clipped: Option<&'a [bool]>,
}

/// A grey card or known material: the median albedo luminance under `mask` becomes `value`.
#[derive(Clone, Copy, Debug)]
pub struct Calibration<'a> {
    /// The known albedo, in (0, 1].
    pub value: f32,
    /// Texels of the reference, the raster's size.
    pub mask: &'a [bool],
}

/// What to do with albedo above 1, which no passive surface has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AboveOne {
    /// Keep the value and count it: it points at a wrong exposure or probe scale.
    #[default]
    Flag,
    /// Clamp to 1 (and still count it).
    Clamp,
}

/// Options for [`solve`].
#[derive(Clone, Copy, Debug)]
pub struct SolveOptions<'a> {
    /// The irradiance floor as a fraction of the largest E/π over the mesh, per channel.
    pub floor: f32,
    /// Albedo above 1.
    pub above_one: AboveOne,
    /// Optional calibration against a known albedo.
    pub calibration: Option<Calibration<'a>>,
}

impl Default for SolveOptions<'_> {
    fn default() -> Self {
        SolveOptions { floor: DEFAULT_FLOOR, above_one: AboveOne::Flag, calibration: None }
    }
}

/// 1% of the largest irradiance over the mesh's normals.
pub const DEFAULT_FLOOR: f32 = 0.01;

/// Confidence reaches 1 at this multiple of the floor: below it, noise in L is amplified by
/// up to this factor relative to the best-lit texels.
const FULL_CONFIDENCE_OVER_FLOOR: f32 = 10.0;

/// Probe directions less reliable than this are the mirror ball's badly sampled rim: beyond
/// 120° from the camera, where one pixel spreads over four times the solid angle it covers at
/// the centre.
pub const RIM_RELIABILITY: f32 = 0.5;

/// An overlapping texel stores one radiance for several surface points.
const OVERLAP_CONFIDENCE: f32 = 0.5;

/// The texel counts a report shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Texels some triangle covers (centre or edge).
    pub covered: usize,
    /// Of those, solved and trusted.
    pub valid: usize,
    /// Under the irradiance floor.
    pub below_floor: usize,
    /// Clipped in the capture.
    pub clipped: usize,
    /// Without a usable normal.
    pub no_normal: usize,
    /// Covered by more than one triangle.
    pub overlapping: usize,
    /// Valid texels with albedo above 1 in some channel (before any clamp).
    pub albedo_above_one: usize,
    /// Channel values where L − Le was negative and clamped to 0.
    pub negative_radiance: usize,
    /// Texels the fill wrote.
    pub filled: usize,
    /// Texels the gutter dilation wrote.
    pub gutter: usize,
}

/// Per-channel statistics of the valid texels' albedo.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AlbedoStats {
    /// Mean.
    pub mean: Rgb<f32>,
    /// 1st percentile.
    pub p01: Rgb<f32>,
    /// 99th percentile.
    pub p99: Rgb<f32>,
}

/// The diffuse map and everything known about each texel.
#[derive(Clone, Debug)]
pub struct Solution {
    /// ρ, linear; black where invalid until [`crate::fill`] runs.
    pub albedo: HdrImage,
    /// Trust in [0, 1] per texel; 0 where invalid or empty.
    pub confidence: Vec<f32>,
    /// Status per texel.
    pub status: Vec<TexelStatus>,
    /// E/π per texel (black where empty).
    pub irradiance: Vec<Rgb<f32>>,
    /// The share of E from the mirror ball's rim per texel, for mirror-ball probes.
    pub rim_share: Option<Vec<f32>>,
    /// The counts.
    pub counts: Counts,
    /// The absolute floor on E/π that was applied, per channel.
    pub floor: Rgb<f32>,
    /// The calibration scale (1 without calibration).
    pub scale: f32,
    /// Statistics of the valid albedo.
    pub stats: AlbedoStats,
}

fn check_size(what: &str, w: usize, h: usize, raster: &UvRaster) -> Result<(), Error> {
    if (w, h) != (raster.width, raster.height) {
        return Err(Error::Invalid(format!(
            "{what} is {w}x{h} but the texture is {}x{}",
            raster.width, raster.height
        )));
    }
    Ok(())
}

fn check_finite(what: &str, image: &HdrImage) -> Result<(), Error> {
    let bad = image.pixels().iter().position(|p| p.iter().any(|c| !c.is_finite()));
    match bad {
        Some(i) => Err(Error::Invalid(format!(
            "{what} has NaN or Inf pixels, the first at ({}, {}); sanitize it first",
            i % image.width(),
            i / image.width()
        ))),
        None => Ok(()),
    }
}

/// The share of each normal's irradiance that comes from the probe's unreliable rim, or
/// `None` when every probe direction is reliable (every mapping but the mirror ball).
fn rim_shares(
    probe: &Probe,
    normals: &[Direction],
    irradiance: &[Rgb<f32>],
) -> Result<Option<Vec<f32>>, Error> {
    let g = probe.geometry();
    let (w, h) = (probe.image().width(), probe.image().height());
    let mut rim = probe.image().clone();
    let mut any = false;
    for y in 0..h {
        for x in 0..w {
            let keep = g.pixel_direction(x, y).is_some_and(|d| g.reliability(d) < RIM_RELIABILITY);
            any |= keep;
            if !keep {
                rim.set(x, y, [0.0; 3]);
            }
        }
    }
    if !any {
        return Ok(None);
    }
    let rim_probe = Probe::new(rim, probe.mapping(), probe.world_from_probe())?;
    // A smooth estimate is enough for a confidence; Hann keeps a rim sun from ringing.
    let rim_irradiance = sh_from_probe(&rim_probe, 2, Window::Hann)?;
    let rim_e = rim_irradiance.eval_batch(normals);
    Ok(Some(
        rim_e
            .par_iter()
            .zip(irradiance)
            .map(|(r, e)| {
                let total = luminance(*e);
                if total > 0.0 { (luminance(*r) / total).clamp(0.0, 1.0) } else { 1.0 }
            })
            .collect(),
    ))
}

/// Nearest-rank percentile of sorted-in-place values.
fn percentile(values: &mut [f32], q: f64) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let k = ((values.len() - 1) as f64 * q).round() as usize;
    let (_, v, _) = values.select_nth_unstable_by(k, f32::total_cmp);
    *v
}

/// Solves for ρ on every covered texel of `raster`, lit by `irradiance` (built from `probe`).
///
/// A texel is valid when some triangle covers it, its normal is usable, the capture did not
/// clip, and E/π is at least the floor in every channel. Invalid texels stay black with
/// confidence 0; [`crate::fill`] fills them from their neighbours.
pub fn solve(
    raster: &UvRaster,
    captured: &Captured,
    irradiance: &dyn Irradiance,
    probe: &Probe,
    options: &SolveOptions,
) -> Result<Solution, Error> {
    let (w, h) = (raster.width, raster.height);
    check_size("the radiance texture", captured.radiance.width(), captured.radiance.height(), raster)?;
    check_finite("the radiance texture", captured.radiance)?;
    if let Some(e) = captured.emission {
        check_size("the emission texture", e.width(), e.height(), raster)?;
        check_finite("the emission texture", e)?;
    }
    if captured.clipped.is_some_and(|c| c.len() != w * h) {
        return Err(Error::Invalid("the clipping mask does not match the texture".into()));
    }
    if !(options.floor.is_finite() && (0.0..1.0).contains(&options.floor)) {
        return Err(Error::Invalid(format!("the irradiance floor must be in [0, 1), got {}", options.floor)));
    }
    if let Some(c) = &options.calibration {
        if !(c.value > 0.0 && c.value <= 1.0) {
            return Err(Error::Invalid(format!("the reference albedo must be in (0, 1], got {}", c.value)));
        }
        if c.mask.len() != w * h {
            return Err(Error::Invalid(format!(
                "the reference mask has {} texels but the texture has {w}x{h}",
                c.mask.len()
            )));
        }
    }

    let covered: Vec<usize> = (0..w * h).filter(|&i| raster.triangle[i] != NO_TRIANGLE).collect();
    let normals: Vec<Option<Direction>> =
        covered.par_iter().map(|&i| Direction::new(glam_vec(raster.normal[i]))).collect();
    let usable: Vec<Direction> = normals.iter().flatten().copied().collect();
    let e_usable = irradiance.eval_batch(&usable);
    let rim = rim_shares(probe, &usable, &e_usable)?;

    let mut floor = [0.0f32; 3];
    for e in &e_usable {
        for c in 0..3 {
            floor[c] = floor[c].max(e[c]);
        }
    }
    floor = floor.map(|m| m * options.floor);

    let mut status = vec![TexelStatus::Empty; w * h];
    let mut albedo = vec![[0.0f32; 3]; w * h];
    let mut confidence = vec![0.0f32; w * h];
    let mut e_texel = vec![[0.0f32; 3]; w * h];
    let mut rim_texel = rim.as_ref().map(|_| vec![0.0f32; w * h]);
    let mut counts = Counts { covered: covered.len(), ..Counts::default() };
    let floor_lum = luminance(floor);
    let mut k = 0;
    for (&i, n) in covered.iter().zip(&normals) {
        counts.overlapping += usize::from(raster.overlap[i]);
        if n.is_none() {
            status[i] = TexelStatus::NoNormal;
            counts.no_normal += 1;
            continue;
        }
        let e = e_usable[k];
        let share = rim.as_ref().map_or(0.0, |r| r[k]);
        k += 1;
        e_texel[i] = e;
        if let Some(r) = &mut rim_texel {
            r[i] = share;
        }
        if captured.clipped.is_some_and(|c| c[i]) {
            status[i] = TexelStatus::Clipped;
            counts.clipped += 1;
            continue;
        }
        if (0..3).any(|c| e[c] < floor[c] || e[c] <= 0.0) {
            status[i] = TexelStatus::BelowFloor;
            counts.below_floor += 1;
            continue;
        }
        let l = captured.radiance.pixels()[i];
        let le = captured.emission.map_or([0.0; 3], |img| img.pixels()[i]);
        let mut rho = [0.0f32; 3];
        for c in 0..3 {
            let reflected = l[c] - le[c];
            if reflected < 0.0 {
                counts.negative_radiance += 1;
            }
            rho[c] = reflected.max(0.0) / e[c];
        }
        albedo[i] = rho;
        status[i] = TexelStatus::Valid;
        counts.valid += 1;
        let lit = if floor_lum > 0.0 {
            ((luminance(e) / floor_lum).ln() / FULL_CONFIDENCE_OVER_FLOOR.ln()).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let overlap = if raster.overlap[i] { OVERLAP_CONFIDENCE } else { 1.0 };
        confidence[i] = lit * raster.coverage[i].clamp(0.0, 1.0) * overlap * (1.0 - share);
    }

    let mut scale = 1.0;
    if let Some(c) = &options.calibration {
        let mut under: Vec<f32> = (0..w * h)
            .filter(|&i| c.mask[i] && status[i] == TexelStatus::Valid)
            .map(|i| luminance(albedo[i]))
            .collect();
        if under.is_empty() {
            return Err(Error::Invalid("the reference mask covers no valid texel".into()));
        }
        let median = percentile(&mut under, 0.5);
        if median <= 0.0 {
            return Err(Error::Invalid("the albedo under the reference mask is black".into()));
        }
        scale = c.value / median;
        for (a, s) in albedo.iter_mut().zip(&status) {
            if *s == TexelStatus::Valid {
                *a = a.map(|v| v * scale);
            }
        }
    }

    for (a, s) in albedo.iter_mut().zip(&status) {
        if *s == TexelStatus::Valid && a.iter().any(|v| *v > 1.0) {
            counts.albedo_above_one += 1;
            if options.above_one == AboveOne::Clamp {
                *a = a.map(|v| v.min(1.0));
            }
        }
    }

    let mut stats = AlbedoStats::default();
    for c in 0..3 {
        let mut values: Vec<f32> =
            (0..w * h).filter(|&i| status[i] == TexelStatus::Valid).map(|i| albedo[i][c]).collect();
        if values.is_empty() {
            continue;
        }
        stats.mean[c] = (values.iter().map(|v| *v as f64).sum::<f64>() / values.len() as f64) as f32;
        stats.p01[c] = percentile(&mut values, 0.01);
        stats.p99[c] = percentile(&mut values, 0.99);
    }

    Ok(Solution {
        albedo: HdrImage::new(w, h, albedo)?,
        confidence,
        status,
        irradiance: e_texel,
        rim_share: rim_texel,
        counts,
        floor,
        scale,
        stats,
    })
}

fn glam_vec(v: [f32; 3]) -> glam::Vec3 {
    glam::Vec3::from(v)
}
