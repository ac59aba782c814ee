//! The per-texel solve: ρ = (L − Le) / (E/π), with every reason a texel cannot be trusted.

use relume_prefilter::{Irradiance, Rgb, share_of, unreliable_part};
use relume_probe::par::prelude::*;
use relume_probe::{Direction, HdrImage, Probe, luminance};
use relume_raster::UvRaster;

use crate::{Error, ErrorKind};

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
    /// The E/π the mesh takes from each texel by shading itself (`relume-visibility`'s
    /// blocked light), the raster's size: E_vis = E(n) − blocked. `None` is the paper's model.
    pub blocked: Option<&'a [Rgb<f32>]>,
    /// The light the mesh throws on itself. `None` is the paper's model.
    pub indirect: Option<Indirect<'a>>,
    /// Whether the solution keeps each texel's E/π, a full-size array beside the albedo.
    pub irradiance: KeepIrradiance,
}

/// Whether [`Solution::irradiance`] is kept.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KeepIrradiance {
    /// The albedo is solved in the array E/π was written to, and no E/π is kept.
    #[default]
    Discard,
    /// E/π per texel is copied before the solve and kept.
    Keep,
}

/// The light other points of the mesh send each texel, from their captured radiance
/// (`relume-visibility`'s transport), the raster's size: E = E_vis + E_ind.
#[derive(Clone, Copy, Debug)]
pub struct Indirect<'a> {
    /// E_ind/π per texel.
    pub light: &'a [Rgb<f32>],
    /// Per texel, the share of E_ind read from texels that cannot be trusted (clipped, or
    /// filled where nothing covers): the texel's confidence drops by that share of its light.
    pub untrusted: &'a [f32],
}

impl Default for SolveOptions<'_> {
    fn default() -> Self {
        SolveOptions {
            floor: DEFAULT_FLOOR,
            above_one: AboveOne::Flag,
            calibration: None,
            blocked: None,
            indirect: None,
            irradiance: KeepIrradiance::Discard,
        }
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

impl Counts {
    /// Both sets of counts together: rows counted apart are summed.
    fn add(self, other: Counts) -> Counts {
        Counts {
            covered: self.covered + other.covered,
            valid: self.valid + other.valid,
            below_floor: self.below_floor + other.below_floor,
            clipped: self.clipped + other.clipped,
            no_normal: self.no_normal + other.no_normal,
            overlapping: self.overlapping + other.overlapping,
            albedo_above_one: self.albedo_above_one + other.albedo_above_one,
            negative_radiance: self.negative_radiance + other.negative_radiance,
            filled: self.filled + other.filled,
            gutter: self.gutter + other.gutter,
        }
    }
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
    /// E/π per texel (black where empty), with [`KeepIrradiance::Keep`].
    pub irradiance: Option<Vec<Rgb<f32>>>,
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
        return Err(Error::new(
            what,
            ErrorKind::SizeMismatch,
            format!("{w}x{h}, but the texture is {}x{}", raster.width, raster.height),
        ));
    }
    Ok(())
}

/// Why a covered texel cannot be trusted, if it cannot: its normal vanished, its capture
/// clipped, or its irradiance `e` is under `floor` (or not positive) in some channel.
pub fn classify(normal: Option<Direction>, clipped: bool, e: Rgb<f32>, floor: Rgb<f32>) -> TexelStatus {
    match normal {
        None => TexelStatus::NoNormal,
        Some(_) => classify_lit(clipped, e, floor),
    }
}

/// [`classify`] for a texel whose normal is usable.
fn classify_lit(clipped: bool, e: Rgb<f32>, floor: Rgb<f32>) -> TexelStatus {
    if clipped {
        TexelStatus::Clipped
    } else if (0..3).any(|c| e[c] < floor[c] || e[c] <= 0.0) {
        TexelStatus::BelowFloor
    } else {
        TexelStatus::Valid
    }
}

/// Nearest-rank percentile of values, reordered in place.
fn percentile(values: &mut [f32], q: f64) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let k = ((values.len() - 1) as f64 * q).round() as usize;
    let (_, v, _) = values.select_nth_unstable_by(k, f32::total_cmp);
    *v
}

/// Checks that every input has the texture's size and finite pixels, and that the options
/// are in range.
fn validate(raster: &UvRaster, captured: &Captured, options: &SolveOptions) -> Result<(), Error> {
    let (w, h) = (raster.width, raster.height);
    let radiance = captured.radiance;
    check_size("the radiance texture", radiance.width(), radiance.height(), raster)?;
    radiance.check_finite("the radiance texture")?;
    if let Some(e) = captured.emission {
        check_size("the emission texture", e.width(), e.height(), raster)?;
        e.check_finite("the emission texture")?;
    }
    if captured.clipped.is_some_and(|c| c.len() != w * h) {
        return Err(Error::new(
            "the clipping mask",
            ErrorKind::SizeMismatch,
            "it does not match the texture",
        ));
    }
    if !(options.floor.is_finite() && (0.0..1.0).contains(&options.floor)) {
        let detail = format!("must be in [0, 1), got {}", options.floor);
        return Err(Error::new("the irradiance floor", ErrorKind::InvalidOption, detail));
    }
    if let Some(c) = &options.calibration {
        if !(c.value > 0.0 && c.value <= 1.0) {
            let detail = format!("must be in (0, 1], got {}", c.value);
            return Err(Error::new("the reference albedo", ErrorKind::InvalidOption, detail));
        }
        if c.mask.len() != w * h {
            let detail = format!("{} texels, but the texture has {w}x{h}", c.mask.len());
            return Err(Error::new("the reference mask", ErrorKind::SizeMismatch, detail));
        }
    }
    if let Some(blocked) = options.blocked
        && blocked.len() != w * h
    {
        let detail = format!("{} texels, but the texture has {w}x{h}", blocked.len());
        return Err(Error::new("the blocked light", ErrorKind::SizeMismatch, detail));
    }
    if let Some(indirect) = options.indirect {
        for (what, len) in
            [("the indirect light", indirect.light.len()), ("its untrusted share", indirect.untrusted.len())]
        {
            if len != w * h {
                let detail = format!("{len} texels, but the texture has {w}x{h}");
                return Err(Error::new(what, ErrorKind::SizeMismatch, detail));
            }
        }
        if indirect.light.iter().flatten().chain(indirect.untrusted).any(|v| !v.is_finite() || *v < 0.0) {
            let detail = "a value is negative or not finite";
            return Err(Error::new("the indirect light", ErrorKind::Invalid, detail));
        }
    }
    Ok(())
}

/// Rows of texels lit, and then solved, as one task: enough texels that a task's irradiance
/// batch keeps both threads busy, few enough that its normals stay small beside the texture.
const ROWS_PER_TASK: usize = 16;

/// What lighting the normals leaves for the solve: per texel, the direct E/π (written over the
/// normal it came from), the luminance of its part from a mirror ball's rim, and whether it is
/// empty, has no normal, or is lit ([`TexelStatus::Valid`] until it is classified).
#[derive(Clone)]
struct Lit {
    direct: Vec<Rgb<f32>>,
    rim_part: Option<Vec<f32>>,
    status: Vec<TexelStatus>,
}

/// Lights every covered texel's normal in place: `normals` becomes each texel's direct
/// E/π, max(0, E(n) − blocked), and 0 where no triangle covers it or its normal vanished. No
/// list of covered texels or of their normals is kept beyond one task's rows.
fn light_texels(
    raster: &UvRaster,
    mut normals: Vec<[f32; 3]>,
    irradiance: &dyn Irradiance,
    probe: &Probe,
    blocked: Option<&[Rgb<f32>]>,
) -> Result<Lit, Error> {
    let w = raster.width;
    let texels = raster.texels();
    let part = unreliable_part(probe, RIM_RELIABILITY)?;
    let mut rim = part.as_ref().map(|_| vec![0.0f32; texels]);
    let mut status = vec![TexelStatus::Empty; texels];
    let task = ROWS_PER_TASK * w;
    let rims = chunks_or_none(rim.as_deref_mut(), texels, task);
    normals.par_chunks_mut(task).zip(status.par_chunks_mut(task)).zip(rims).enumerate().for_each(
        |(k, ((e, status), rim))| {
            let start = k * task;
            let mut lit = Vec::new();
            let mut directions = Vec::new();
            for (j, n) in e.iter_mut().enumerate() {
                // Only covered texels are turned into directions.
                let direction = raster.is_covered(start + j).then(|| Direction::new(glam::Vec3::from(*n)));
                match direction {
                    Some(Some(d)) => {
                        lit.push(j);
                        directions.push(d);
                        status[j] = TexelStatus::Valid;
                        continue;
                    }
                    Some(None) => status[j] = TexelStatus::NoNormal,
                    None => {}
                }
                // Only a normal that is there is overwritten: the empty part stays unwritten.
                if *n != [0.0; 3] {
                    *n = [0.0; 3];
                }
            }
            let values = irradiance.eval_batch(&directions);
            for (&j, v) in lit.iter().zip(values) {
                let lost = blocked.map_or([0.0; 3], |b| b[start + j]);
                e[j] = [0, 1, 2].map(|c| (v[c] - lost[c]).max(0.0));
            }
            if let (Some(rim), Some(part)) = (rim, &part) {
                for (&j, n) in lit.iter().zip(&directions) {
                    rim[j] = luminance(part.eval(*n));
                }
            }
        },
    );
    Ok(Lit { direct: normals, rim_part: rim, status })
}

/// `values` in chunks of `task` texels, or one `None` per chunk of `texels` where there are none.
fn chunks_or_none(values: Option<&mut [f32]>, texels: usize, task: usize) -> Vec<Option<&mut [f32]>> {
    match values {
        Some(v) => v.chunks_mut(task).map(Some).collect(),
        None => (0..texels.div_ceil(task)).map(|_| None).collect(),
    }
}

/// Adds the indirect light, scaled by `indirect_scale` into the probe's units, to each lit
/// texel's direct E/π, and turns its rim part into its share of the total.
fn add_indirect(lit: &mut Lit, indirect: Option<Indirect>, indirect_scale: f32) {
    let task = 1 << 14;
    let rims = chunks_or_none(lit.rim_part.as_deref_mut(), lit.status.len(), task);
    lit.direct.par_chunks_mut(task).zip(lit.status.par_chunks(task)).zip(rims).enumerate().for_each(
        |(k, ((e, status), mut rim))| {
            for j in (0..e.len()).filter(|&j| status[j] == TexelStatus::Valid) {
                let i = k * task + j;
                let thrown = indirect.map_or([0.0; 3], |d| d.light[i].map(|v| v * indirect_scale));
                e[j] = [0, 1, 2].map(|c| e[j][c] + thrown[c]);
                if let Some(rim) = rim.as_deref_mut() {
                    rim[j] = share_of(rim[j], e[j]);
                }
            }
        },
    );
}

/// ρ = (L − Le)/(E/π) per channel, negative reflected radiance clamped to 0 and counted.
fn divide(l: Rgb<f32>, le: Rgb<f32>, e: Rgb<f32>, negative: &mut usize) -> Rgb<f32> {
    [0, 1, 2].map(|c| {
        let reflected = l[c] - le[c];
        *negative += usize::from(reflected < 0.0);
        reflected.max(0.0) / e[c]
    })
}

/// Trust in a valid texel: how far its E clears the floor, its coverage, overlap and the
/// share of its light from the probe's unreliable rim.
fn confidence(e: Rgb<f32>, floor_lum: f32, coverage: f32, overlap: bool, rim: f32) -> f32 {
    let lit = if floor_lum > 0.0 {
        ((luminance(e) / floor_lum).ln() / FULL_CONFIDENCE_OVER_FLOOR.ln()).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let overlap = if overlap { OVERLAP_CONFIDENCE } else { 1.0 };
    lit * coverage.clamp(0.0, 1.0) * overlap * (1.0 - rim)
}

/// Scales the valid texels so that the median luminance under the reference mask is its value;
/// returns the scale.
fn calibrate(c: &Calibration, albedo: &mut [Rgb<f32>], status: &[TexelStatus]) -> Result<f32, Error> {
    let mut under: Vec<f32> = (0..albedo.len())
        .filter(|&i| c.mask[i] && status[i] == TexelStatus::Valid)
        .map(|i| luminance(albedo[i]))
        .collect();
    if under.is_empty() {
        return Err(Error::new("the reference mask", ErrorKind::NoReference, unmeasured(c, status)));
    }
    let median = percentile(&mut under, 0.5);
    if median <= 0.0 {
        return Err(Error::new(
            "the reference mask",
            ErrorKind::NoReference,
            "the albedo under the reference mask is black",
        ));
    }
    let scale = c.value / median;
    for (a, s) in albedo.iter_mut().zip(status) {
        if *s == TexelStatus::Valid {
            *a = a.map(|v| v * scale);
        }
    }
    Ok(scale)
}

/// Why no texel under the mask was solved: what the texels it covers are.
fn unmeasured(c: &Calibration, status: &[TexelStatus]) -> String {
    let under: Vec<TexelStatus> = status.iter().zip(c.mask).filter(|(_, m)| **m).map(|(s, _)| *s).collect();
    if under.is_empty() {
        return "the reference mask covers no texel: nothing in it is white".into();
    }
    let count = |kind: TexelStatus| under.iter().filter(|s| **s == kind).count();
    format!(
        "the reference mask covers {} texels, and none is solved: {} outside the mesh's UVs, {} under the irradiance floor, {} clipped, {} without a normal",
        under.len(),
        count(TexelStatus::Empty),
        count(TexelStatus::BelowFloor),
        count(TexelStatus::Clipped),
        count(TexelStatus::NoNormal)
    )
}

/// `v`'s bits mapped so that their unsigned order is [`f32::total_cmp`]'s order.
fn order_key(v: f32) -> u32 {
    let bits = v.to_bits();
    if bits >> 31 == 1 { !bits } else { bits | 1 << 31 }
}

/// The inverse of [`order_key`].
fn from_order_key(key: u32) -> f32 {
    f32::from_bits(if key >> 31 == 1 { key & !(1 << 31) } else { !key })
}

/// The bucket of a 16-bit histogram that holds the `rank`-th value (from 0), and the rank
/// within it.
fn bucket_of(histogram: &[u32], mut rank: usize) -> (u32, usize) {
    for (bucket, &n) in histogram.iter().enumerate() {
        if rank < n as usize {
            return (bucket as u32, rank);
        }
        rank -= n as usize;
    }
    (u16::MAX as u32, 0)
}

/// Pieces that the albedo's statistics split the texels into: few, so that the pieces'
/// histograms (768 KiB each for three channels) stay small beside the texture, and enough to
/// keep two threads busy.
const STATISTICS_PIECES: usize = 4;

/// Bins of a histogram of 16 bits of an order key.
const KEY_BINS: usize = 1 << 16;

/// One piece's first pass: per channel the sum of its values in order and a histogram of the
/// high 16 bits of their order keys, channel after channel; and how many values it holds.
struct FirstPass<const N: usize> {
    sums: [f64; N],
    count: usize,
    high: Vec<u32>,
}

impl<const N: usize> FirstPass<N> {
    fn of(values: impl Iterator<Item = [f32; N]>) -> FirstPass<N> {
        let mut pass = FirstPass { sums: [0.0; N], count: 0, high: vec![0u32; N * KEY_BINS] };
        for v in values {
            for c in 0..N {
                pass.sums[c] += v[c] as f64;
                pass.high[c * KEY_BINS + (order_key(v[c]) >> 16) as usize] += 1;
            }
            pass.count += 1;
        }
        pass
    }
}

/// Per channel, histograms of the low 16 bits of the keys in its two `buckets` (high 16 bits):
/// channel after channel, the first bucket's and then the second's.
fn low_counts<const N: usize>(values: impl Iterator<Item = [f32; N]>, buckets: &[[u32; 2]; N]) -> Vec<u32> {
    let mut low = vec![0u32; 2 * N * KEY_BINS];
    for v in values {
        for c in 0..N {
            let key = order_key(v[c]);
            for (q, &bucket) in buckets[c].iter().enumerate() {
                if key >> 16 == bucket {
                    low[(2 * c + q) * KEY_BINS + (key & 0xFFFF) as usize] += 1;
                }
            }
        }
    }
    low
}

/// The sum of histograms of `len` bins.
fn summed<'a>(parts: impl Iterator<Item = &'a [u32]>, len: usize) -> Vec<u32> {
    let mut total = vec![0u32; len];
    for part in parts {
        total.iter_mut().zip(part).for_each(|(t, n)| *t += n);
    }
    total
}

/// Per channel, the mean, and the 1st and 99th percentiles (nearest rank, in
/// [`f32::total_cmp`]'s order) of the values `piece(0..pieces)` yields; `None` for no values.
/// Two passes over them and no copy: the first sums them and counts the high 16 bits of their
/// order keys, which finds each rank's bucket; the second counts the low 16 bits within those
/// buckets. Every channel is read in the same pass, where a pass per channel read the texels
/// three times as often. The pieces are read side by side; each sum is in order within a piece
/// and over the pieces in turn, and counts are integers, so nothing depends on the threads.
fn mean_low_and_high<const N: usize, I: Iterator<Item = [f32; N]>>(
    pieces: usize,
    piece: impl Fn(usize) -> I + Sync,
) -> Option<[(f32, f32, f32); N]> {
    let first: Vec<FirstPass<N>> = (0..pieces).into_par_iter().map(|k| FirstPass::of(piece(k))).collect();
    let count: usize = first.iter().map(|p| p.count).sum();
    if count == 0 {
        return None;
    }
    let high = summed(first.iter().map(|p| p.high.as_slice()), N * KEY_BINS);
    let rank = |q: f64| ((count - 1) as f64 * q).round() as usize;
    // Each channel's buckets of the two ranks, and the rank within each.
    let channel = |c: usize| &high[c * KEY_BINS..(c + 1) * KEY_BINS];
    let found: [[(u32, usize); 2]; N] =
        std::array::from_fn(|c| [0.01, 0.99].map(|q| bucket_of(channel(c), rank(q))));
    let buckets = found.map(|pair| pair.map(|(bucket, _)| bucket));
    let lows: Vec<Vec<u32>> = (0..pieces).into_par_iter().map(|k| low_counts(piece(k), &buckets)).collect();
    let low = summed(lows.iter().map(Vec::as_slice), 2 * N * KEY_BINS);
    let sums = first.iter().fold([0.0f64; N], |s, p| std::array::from_fn(|c| s[c] + p.sums[c]));
    Some(std::array::from_fn(|c| {
        let value = |q: usize| {
            let (bucket, rank) = found[c][q];
            let bins = &low[(2 * c + q) * KEY_BINS..(2 * c + q + 1) * KEY_BINS];
            from_order_key(bucket << 16 | bucket_of(bins, rank).0)
        };
        ((sums[c] / count as f64) as f32, value(0), value(1))
    }))
}

/// Per-channel mean and 1st and 99th percentiles of the texels of `albedo` whose `status` is
/// valid, read in place, a few pieces at a time: [`Solution::stats`] of a whole solve, or of a
/// part of one, such as a page cut out of an atlas. Texels past the shorter of the two are not
/// read; with no valid texel, every statistic is 0.
pub fn statistics(albedo: &[Rgb<f32>], status: &[TexelStatus]) -> AlbedoStats {
    let len = albedo.len().min(status.len());
    let size = len.div_ceil(STATISTICS_PIECES).max(1);
    let piece = |k: usize| {
        let range = (k * size).min(len)..((k + 1) * size).min(len);
        let (albedo, status) = (&albedo[range.clone()], &status[range]);
        albedo.iter().zip(status).filter(|(_, s)| **s == TexelStatus::Valid).map(|(a, _)| *a)
    };
    let mut stats = AlbedoStats::default();
    for (c, (mean, p01, p99)) in mean_low_and_high(STATISTICS_PIECES, piece).into_iter().flatten().enumerate()
    {
        (stats.mean[c], stats.p01[c], stats.p99[c]) = (mean, p01, p99);
    }
    stats
}

/// Solves for ρ on every covered texel of `raster`, lit by `irradiance` (built from `probe`).
///
/// A texel is valid when some triangle covers it, its normal is usable, the capture did not
/// clip, and E/π is at least the floor in every channel ([`classify`]). Invalid texels stay
/// black with confidence 0; [`crate::fill`] fills them from their neighbours.
///
/// The solve takes the raster: its normals become each texel's E/π and then its albedo, and its
/// coverage becomes the confidence, each in place, so that the solve adds one byte per texel to
/// what the raster held. Clone the raster to keep it.
///
/// With a calibration, the captured radiance is in unknown units, and so is the indirect light
/// gathered from it, while the probe's is not: the solve is repeated with the indirect light
/// in the calibrated units until the calibration scale settles.
pub fn solve(
    mut raster: UvRaster,
    captured: &Captured,
    irradiance: &dyn Irradiance,
    probe: &Probe,
    options: &SolveOptions,
) -> Result<Solution, Error> {
    validate(&raster, captured, options)?;
    let normals = std::mem::take(&mut raster.normal);
    let coverage = std::mem::take(&mut raster.coverage);
    let lit = light_texels(&raster, normals, irradiance, probe, options.blocked)?;
    let (w, h, overlap) = (raster.width, raster.height, std::mem::take(&mut raster.overlap));
    // What is left of the raster (its owners, and positions a caller kept) goes before the
    // albedo's statistics and the rounds.
    drop(raster);
    let surface = Surface { width: w, height: h, overlap: &overlap };
    let rounds = options.indirect.is_some() && options.calibration.is_some();
    // Each round starts again from the direct light and the coverage, which a round overwrites.
    let again = rounds.then(|| (lit.clone(), coverage.clone()));
    let mut solution = solve_once(&surface, captured, options, (lit, coverage), 1.0)?;
    let Some((lit, coverage)) = again else {
        return Ok(solution);
    };
    for _ in 0..CALIBRATION_ROUNDS {
        let previous = solution.scale;
        // Each round's calibration scales the captured radiance itself: the next round's
        // indirect light takes that scale.
        solution = solve_once(&surface, captured, options, (lit.clone(), coverage.clone()), previous)?;
        if (solution.scale / previous - 1.0).abs() < CALIBRATION_SETTLED {
            break;
        }
    }
    Ok(solution)
}

/// Rounds of the calibrated solve with indirect light, at most: each shrinks the scale's change
/// by the indirect share of the card's light.
const CALIBRATION_ROUNDS: usize = 8;

/// The calibration scale has settled when a round changes it by less than this.
const CALIBRATION_SETTLED: f32 = 1e-5;

/// What the solve keeps of the raster once its normals are lit.
struct Surface<'a> {
    width: usize,
    height: usize,
    overlap: &'a [bool],
}

/// One solve from the lit texels and their coverage, the indirect light scaled by
/// `indirect_scale` into the probe's units.
fn solve_once(
    surface: &Surface,
    captured: &Captured,
    options: &SolveOptions,
    (mut lit, coverage): (Lit, Vec<f32>),
    indirect_scale: f32,
) -> Result<Solution, Error> {
    let (w, h) = (surface.width, surface.height);
    add_indirect(&mut lit, options.indirect, indirect_scale);
    let Lit { direct: mut albedo, rim_part: rim_texel, mut status } = lit;
    // The albedo's array holds E/π until each texel's albedo replaces it.
    let larger = |a: [f32; 3], b: &[f32; 3]| [0, 1, 2].map(|c| a[c].max(b[c]));
    let max = albedo
        .par_chunks(1 << 16)
        .map(|chunk| chunk.iter().fold([0.0f32; 3], larger))
        .collect::<Vec<_>>()
        .iter()
        .fold([0.0f32; 3], larger);
    let floor = max.map(|m| m * options.floor);
    let kept = (options.irradiance == KeepIrradiance::Keep).then(|| sparse_copy(&albedo));
    // The coverage's array becomes the confidence.
    let mut confidences = coverage;
    let task = ROWS_PER_TASK * w;
    let texel = Texels { surface, captured, options, rim: rim_texel.as_deref(), floor, indirect_scale };
    let counts: Vec<Counts> = status
        .par_chunks_mut(task)
        .zip(albedo.par_chunks_mut(task))
        .zip(confidences.par_chunks_mut(task))
        .enumerate()
        .map(|(k, ((status, albedo), confidence))| texel.solve_rows(k * task, status, albedo, confidence))
        .collect();
    let mut counts = counts.into_iter().fold(Counts::default(), Counts::add);
    let scale = match &options.calibration {
        Some(c) => calibrate(c, &mut albedo, &status)?,
        None => 1.0,
    };
    counts.albedo_above_one = albedo
        .par_chunks_mut(task)
        .zip(status.par_chunks(task))
        .map(|(albedo, status)| {
            let mut above = 0;
            let valid = albedo.iter_mut().zip(status).filter(|(_, s)| **s == TexelStatus::Valid);
            for (a, _) in valid.filter(|(a, _)| a.iter().any(|v| *v > 1.0)) {
                above += 1;
                if options.above_one == AboveOne::Clamp {
                    *a = a.map(|v| v.min(1.0));
                }
            }
            above
        })
        .sum();
    let stats = statistics(&albedo, &status);
    Ok(Solution {
        albedo: HdrImage::new(w, h, albedo)?,
        confidence: confidences,
        status,
        irradiance: kept,
        rim_share: rim_texel,
        counts,
        floor,
        scale,
        stats,
    })
}

/// A copy of `values` that writes only the non-zero ones, so that the pages of the texture's
/// empty part stay untouched (and unallocated) in the copy as in the original.
fn sparse_copy(values: &[Rgb<f32>]) -> Vec<Rgb<f32>> {
    let mut copy = vec![[0.0f32; 3]; values.len()];
    copy.par_chunks_mut(1 << 14).zip(values.par_chunks(1 << 14)).for_each(|(to, from)| {
        for (t, f) in to.iter_mut().zip(from).filter(|(_, f)| **f != [0.0; 3]) {
            *t = *f;
        }
    });
    copy
}

/// What every texel of one solve reads.
struct Texels<'a> {
    surface: &'a Surface<'a>,
    captured: &'a Captured<'a>,
    options: &'a SolveOptions<'a>,
    rim: Option<&'a [f32]>,
    floor: Rgb<f32>,
    indirect_scale: f32,
}

impl Texels<'_> {
    /// Classifies and solves the texels from `start`, one slot of each output per texel, and
    /// counts them. On entry `albedo` holds each texel's E/π, `confidence` its coverage, and
    /// `status` whether it is empty, has no normal, or is lit.
    fn solve_rows(
        &self,
        start: usize,
        status: &mut [TexelStatus],
        albedo: &mut [Rgb<f32>],
        confidence: &mut [f32],
    ) -> Counts {
        let mut counts = Counts::default();
        for k in 0..status.len() {
            let i = start + k;
            if status[k] == TexelStatus::Empty {
                continue;
            }
            counts.covered += 1;
            counts.overlapping += usize::from(self.surface.overlap[i]);
            let e = std::mem::replace(&mut albedo[k], [0.0; 3]);
            let coverage = std::mem::replace(&mut confidence[k], 0.0);
            if status[k] == TexelStatus::Valid {
                status[k] = classify_lit(self.captured.clipped.is_some_and(|c| c[i]), e, self.floor);
            }
            match status[k] {
                TexelStatus::NoNormal => counts.no_normal += 1,
                TexelStatus::Clipped => counts.clipped += 1,
                TexelStatus::BelowFloor => counts.below_floor += 1,
                TexelStatus::Empty => {}
                TexelStatus::Valid => {
                    let le = self.captured.emission.map_or([0.0; 3], |img| img.pixels()[i]);
                    albedo[k] =
                        divide(self.captured.radiance.pixels()[i], le, e, &mut counts.negative_radiance);
                    counts.valid += 1;
                    confidence[k] = self.confidence(i, e, coverage);
                }
            }
        }
        counts
    }

    /// A valid texel's confidence, less the share of its light the interreflection cannot vouch
    /// for.
    fn confidence(&self, i: usize, e: Rgb<f32>, coverage: f32) -> f32 {
        let untrusted = self.options.indirect.map_or(0.0, |d| {
            let thrown = luminance(d.light[i]) * self.indirect_scale;
            (d.untrusted[i] * thrown / luminance(e).max(f32::MIN_POSITIVE)).min(1.0)
        });
        let share = self.rim.map_or(0.0, |r| r[i]);
        confidence(e, luminance(self.floor), coverage, self.surface.overlap[i], share) * (1.0 - untrusted)
    }
}

#[cfg(test)]
mod tests {
    /// The percentiles equal the values a sort puts at the nearest ranks, for values of any
    /// sign and size, many of them equal and many sharing the high 16 bits of their keys.
    #[test]
    fn the_percentiles_are_the_sorted_values_at_the_nearest_ranks() {
        let mut seed = 12345u64;
        for len in [1usize, 2, 3, 99, 100, 101, 1000, 4099] {
            let values: Vec<f32> = (0..len)
                .map(|_| {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    let u = (seed >> 40) as f32 / (1u64 << 24) as f32;
                    match seed % 4 {
                        0 => -u * 3.0,
                        1 => 1.0 + u * 1e-6,
                        2 => (u * 8.0).floor() / 8.0,
                        _ => u * 1e3,
                    }
                })
                .collect();
            let mut sorted = values.clone();
            sorted.sort_by(f32::total_cmp);
            let rank = |q: f64| ((len - 1) as f64 * q).round() as usize;
            let expect = (sorted[rank(0.01)], sorted[rank(0.99)]);
            // Whole, and in three pieces of any sizes.
            assert_eq!(percentiles(1, |_| values.iter().map(|&v| [v])), vec![expect], "{len} values");
            let cuts = [0, len / 7, len / 2, len];
            let pieces = percentiles(3, |k| values[cuts[k]..cuts[k + 1]].iter().map(|&v| [v]));
            assert_eq!(pieces, vec![expect], "{len} values in pieces");
            // Three channels read together keep apart: the second is the values reversed and
            // negated, whose percentiles are the first's, swapped and negated.
            let both = percentiles(3, |k| values[cuts[k]..cuts[k + 1]].iter().map(|&v| [v, -v, 2.0]));
            assert_eq!(
                both,
                vec![expect, (-expect.1, -expect.0), (2.0, 2.0)],
                "{len} values, three channels"
            );
        }
    }

    /// The percentiles [`super::mean_low_and_high`] finds, channel by channel.
    fn percentiles<const N: usize, I: Iterator<Item = [f32; N]>>(
        pieces: usize,
        piece: impl Fn(usize) -> I + Sync,
    ) -> Vec<(f32, f32)> {
        super::mean_low_and_high(pieces, piece).unwrap().iter().map(|&(_, p01, p99)| (p01, p99)).collect()
    }

    /// The mean is the values' sum over their count, summed in f64.
    #[test]
    fn the_mean_is_the_sum_over_the_count() {
        let values: Vec<f32> = (0..1000).map(|k| (k % 17) as f32 * 0.25).collect();
        let want = values.iter().map(|&v| v as f64).sum::<f64>() / 1000.0;
        let cuts = [0, 300, 301, 1000];
        let got = super::mean_low_and_high(3, |k| values[cuts[k]..cuts[k + 1]].iter().map(|&v| [v])).unwrap();
        assert_eq!(got[0].0, want as f32);
        assert!(super::mean_low_and_high(2, |_| std::iter::empty::<[f32; 1]>()).is_none());
    }

    #[test]
    fn the_percentiles_are_the_nearest_ranks_whatever_the_order() {
        // 0..=100 in a scrambled order: ranks 1 and 99 of 101 values.
        let values: Vec<f32> = (0..=100).map(|k| ((k * 37) % 101) as f32).collect();
        let of = |v: &[f32]| percentiles(1, |_| v.iter().map(|&v| [v]))[0];
        assert_eq!(of(&values), (1.0, 99.0));
        assert_eq!(of(&[7.0]), (7.0, 7.0));
        assert_eq!(of(&[3.0, 1.0]), (1.0, 3.0));
    }

    /// The statistics of a part are those of its valid texels alone, whatever the others hold;
    /// a status shorter than the albedo reads no texel past it.
    #[test]
    fn the_statistics_read_the_valid_texels_only() {
        use super::TexelStatus::{BelowFloor, Empty, Valid};
        // 0..=100 valid, each beside an invalid texel of a value far from them.
        let albedo: Vec<[f32; 3]> =
            (0..=100).flat_map(|k| [[k as f32, 2.0 * k as f32, 1.0], [1e6; 3]]).collect();
        let status: Vec<_> =
            (0..=100).flat_map(|k| [Valid, if k % 2 == 0 { Empty } else { BelowFloor }]).collect();
        let s = super::statistics(&albedo, &status);
        assert_eq!((s.mean, s.p01, s.p99), ([50.0, 100.0, 1.0], [1.0, 2.0, 1.0], [99.0, 198.0, 1.0]));
        let s = super::statistics(&albedo, &status[..4]);
        assert_eq!((s.mean, s.p01, s.p99), ([0.5, 1.0, 1.0], [0.0, 0.0, 1.0], [1.0, 2.0, 1.0]));
        assert_eq!(super::statistics(&albedo, &[]), super::AlbedoStats::default());
    }
}
