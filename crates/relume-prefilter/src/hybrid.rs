//! The fix for the sun: the few brightest compact sources integrated exactly, per normal, and
//! the smooth remainder in low-order spherical harmonics.

use relume_probe::par::prelude::*;
use relume_probe::{Direction, HdrImage, Probe, luminance};

use crate::ExactIrradiance;
use crate::samples::PixelSource;
use crate::sh::{ShIrradiance, Window};
use crate::{Error, Irradiance, Rgb};

/// How the hybrid method integrates what remains once the sources are taken out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Remainder {
    /// Spherical harmonics of this order: the paper's low-frequency model.
    Sh(usize),
    /// Exact quadrature after averaging down by 2^level: slower per normal, no ringing.
    Exact(u32),
}

impl Remainder {
    /// Report form, such as `sh2` or `exact4`.
    pub fn label(self) -> String {
        match self {
            Remainder::Sh(order) => format!("sh{order}"),
            Remainder::Exact(level) => format!("exact{level}"),
        }
    }
}

/// Hybrid parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HybridParams {
    /// How the remainder is integrated.
    pub remainder: Remainder,
    /// At most this many sources, the most powerful first.
    pub max_sources: usize,
    /// A pixel belongs to a source when its luminance is at least `threshold` × the probe's
    /// mean luminance (weighted by solid angle).
    pub threshold: f32,
}

impl Default for HybridParams {
    fn default() -> Self {
        HybridParams { remainder: Remainder::Sh(2), max_sources: 4, threshold: 20.0 }
    }
}

/// One extracted source, for reports.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceInfo {
    /// Solid-angle-weighted mean direction.
    pub direction: Direction,
    /// Total solid angle.
    pub solid_angle: f64,
    /// ∫ (L − background) dΩ per channel.
    pub power: Rgb<f64>,
    /// Pixels in it.
    pub pixels: usize,
}

/// Exact compact sources plus SH for the rest.
pub struct HybridIrradiance {
    /// Shared, because `auto` builds one for all its hybrid candidates and its reference.
    sources: std::sync::Arc<ExactIrradiance>,
    remainder: RemainderIrradiance,
    info: Vec<SourceInfo>,
    clamped: std::sync::atomic::AtomicU64,
}

/// How the remainder is evaluated.
pub(crate) enum RemainderIrradiance {
    Sh(ShIrradiance),
    Exact(ExactIrradiance),
}

/// A compact source's pixels are split into this many sub-pixels per axis, so that a source
/// straddling a normal's horizon is clipped at sub-pixel resolution.
const SUBDIVISION: usize = 4;

/// A source of more pixels than this is clipped finely enough by its own pixels, and is not
/// split: splitting the 14 500-pixel sky of adams_place_bridge 4 × 4 made 232 000 parts and
/// tripled the cost of the reference.
const SPLIT_PIXELS: usize = 1024;

/// Sub-pixels per axis for a source of `pixels` pixels.
fn subdivision(pixels: usize) -> usize {
    if pixels <= SPLIT_PIXELS { SUBDIVISION } else { 1 }
}

/// A probe split into its compact bright sources and the rest, as [`split`] gives it.
pub struct Split {
    /// Each source's excess over its ring background, one list per source, in sub-pixels so
    /// that a horizon or a shadow edge clips it finely; most powerful first.
    pub sources: Vec<PixelSource>,
    /// What each source is.
    pub info: Vec<SourceInfo>,
    /// The pixels the sources were taken from, by index, each with what is left there: the
    /// remainder differs from the probe only in these.
    pub changes: Vec<(usize, Rgb<f32>)>,
}

impl Split {
    /// The probe with the sources' excess taken out: a copy of `probe`, the probe this split
    /// was made from, with [`Split::changes`] applied.
    pub fn remainder(&self, probe: &Probe) -> Result<Probe, Error> {
        let mut image = probe.image().clone();
        for &(i, left) in &self.changes {
            image.set(i % image.width(), i / image.width(), left);
        }
        Probe::new(image, probe.geometry().mapping(), probe.world_from_probe())
    }
}

/// Finds the compact bright sources of `probe` (at most `params.max_sources`, each brighter
/// than `params.threshold` times the mean) and takes them out: the split the hybrid method
/// integrates, and what visibility traces shadow rays toward.
pub fn split(probe: &Probe, params: &HybridParams) -> Result<Split, Error> {
    let g = probe.geometry();
    let light = crate::samples::row_lights(g, probe.image(), &crate::samples::PixelTables::new(g));
    split_with(probe, params, &g.shared_solid_angles(), &light)
}

/// [`split`] with each pixel row's light already measured, as [`Cells::light`] gives it when
/// the cells were read from `probe`: the split then reads only the rows that can hold a source.
///
/// [`Cells::light`]: crate::samples::Cells::light
pub fn split_lit(probe: &Probe, params: &HybridParams, light: &[RowLight]) -> Result<Split, Error> {
    if light.len() != probe.geometry().height() {
        return Err(Error::parameter(
            "light",
            format!("{} rows of light for a probe of {} rows", light.len(), probe.geometry().height()),
        ));
    }
    split_with(probe, params, &probe.geometry().shared_solid_angles(), light)
}

fn split_with(
    probe: &Probe,
    params: &HybridParams,
    omega: &relume_probe::mapping::SolidAngles,
    light: &[RowLight],
) -> Result<Split, Error> {
    let (clusters, candidate) = find_clusters(probe, omega, light, params);
    // Each source reads only the probe, so the sources are taken side by side.
    let taken: Vec<Taken> =
        clusters.par_iter().map(|cluster| take_source(probe, omega, cluster, &candidate)).collect();
    let mut split = Split { sources: Vec::new(), info: Vec::new(), changes: Vec::new() };
    for one in taken {
        split.changes.extend(one.left);
        split.sources.push(one.source);
        split.info.push(one.info);
    }
    Ok(split)
}

impl HybridIrradiance {
    /// Extracts the sources of `probe` and projects the remainder.
    pub fn new(probe: &Probe, params: &HybridParams) -> Result<HybridIrradiance, Error> {
        HybridIrradiance::from_split(probe, &split(probe, params)?, params.remainder)
    }

    /// The hybrid over a split of `probe` already made: `auto` splits a probe once for the
    /// reference and every hybrid candidate.
    pub fn from_split(probe: &Probe, split: &Split, remainder: Remainder) -> Result<HybridIrradiance, Error> {
        let remainder = match remainder {
            Remainder::Sh(order) => {
                RemainderIrradiance::Sh(crate::sh_from_probe(&split.remainder(probe)?, order, Window::None)?)
            }
            // Averaged blocks need no copy of the probe, nor of its cells: only the blocks the
            // sources touched are summed again.
            Remainder::Exact(level) if level > 0 => {
                let cells = crate::samples::Cells::from_probe(probe, level)?;
                let changed = cells.changed(probe, &split.changes)?;
                RemainderIrradiance::Exact(ExactIrradiance::from_changed_cells(&cells, &changed))
            }
            Remainder::Exact(_) => {
                RemainderIrradiance::Exact(ExactIrradiance::new(&split.remainder(probe)?, 0)?)
            }
        };
        Ok(HybridIrradiance::from_parts(split, sources_irradiance(split), remainder))
    }

    /// The split's sources, their evaluator, and a remainder built by the caller.
    pub(crate) fn from_parts(
        split: &Split,
        sources: std::sync::Arc<ExactIrradiance>,
        remainder: RemainderIrradiance,
    ) -> HybridIrradiance {
        HybridIrradiance { sources, remainder, info: split.info.clone(), clamped: Default::default() }
    }

    /// The extracted sources, most powerful first.
    pub fn sources(&self) -> &[SourceInfo] {
        &self.info
    }
}

/// The exact evaluator of all of `split`'s sources.
pub(crate) fn sources_irradiance(split: &Split) -> std::sync::Arc<ExactIrradiance> {
    std::sync::Arc::new(ExactIrradiance::from_sources(&split.sources))
}

/// The compact bright clusters of `probe`, most powerful first and at most `max_sources`, and
/// the set of pixels bright enough to belong to one.
fn find_clusters(
    probe: &Probe,
    omega: &relume_probe::mapping::SolidAngles,
    rows: &[RowLight],
    params: &HybridParams,
) -> (Vec<Vec<usize>>, Mask) {
    let g = probe.geometry();
    let (w, h) = (g.width(), g.height());
    let image = probe.image();
    // Added in row order, so that the mean does not depend on the thread count.
    let (lum_power, total_omega) = rows.iter().fold((0.0, 0.0), |(p, o), r| (p + r.power, o + r.omega));
    let mean = lum_power / total_omega.max(1e-30);
    let cut = (params.threshold as f64 * mean).max(f64::MIN_POSITIVE);
    let lit: Vec<usize> = (0..h).filter(|&y| rows[y].brightest >= cut).collect();
    // Every pixel of a lat-long is valid: the test per pixel, with its division, is skipped.
    let every_valid = g.mapping() == relume_probe::Mapping::LatLong;
    let candidates: Vec<usize> = lit
        .iter()
        .flat_map(|&y| (y * w..(y + 1) * w).filter(move |&i| every_valid || g.is_valid(i % w, i / w)))
        .filter(|&i| luminance(image.pixels()[i]) as f64 >= cut)
        .collect();
    let mut bright = Mask::over_rows(&lit, w, h);
    for &i in &candidates {
        bright.insert(i);
    }
    let wraps = g.mapping() == relume_probe::Mapping::LatLong;
    let clusters = components(&candidates, &bright, w, h, wraps);
    let power_of = |c: &Vec<usize>| {
        c.iter().map(|&i| luminance(image.pixels()[i]) as f64 * omega.at_index(i)).sum::<f64>()
    };
    let mut ranked: Vec<(f64, Vec<usize>)> = clusters.into_iter().map(|c| (power_of(&c), c)).collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut clusters: Vec<Vec<usize>> = ranked.into_iter().map(|(_, c)| c).collect();
    clusters.truncate(params.max_sources);
    (clusters, bright)
}

/// One pixel row's light, as the split measures the probe: Σ max(0, Y) Ω over its valid
/// pixels, their Ω, and its brightest luminance Y.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowLight {
    power: f64,
    omega: f64,
    brightest: f64,
}

impl Default for RowLight {
    fn default() -> RowLight {
        RowLight { power: 0.0, omega: 0.0, brightest: f64::NEG_INFINITY }
    }
}

impl RowLight {
    /// Adds a valid pixel of radiance `l` and solid angle `omega`.
    pub(crate) fn add(&mut self, l: Rgb<f32>, omega: f64) {
        let lum = luminance(l);
        self.power += lum.max(0.0) as f64 * omega;
        self.omega += omega;
        self.brightest = self.brightest.max(lum as f64);
    }

    /// A lat-long row, whose pixels are all valid and share one solid angle `omega`: the
    /// luminance summed in four f64 lanes, so that the loop vectorises, and scaled once.
    pub(crate) fn latlong(row: &[Rgb<f32>], omega: f64) -> RowLight {
        let mut lanes = [0.0f64; 4];
        // Each lane keeps its own brightest too: one running maximum over the row is a chain
        // of dependent compares, which held the loop to one pixel per compare's latency.
        let mut brightest = [f32::NEG_INFINITY; 4];
        let (chunks, rest) = row.as_chunks::<4>();
        for chunk in chunks {
            for ((lane, top), l) in lanes.iter_mut().zip(&mut brightest).zip(chunk) {
                let lum = luminance(*l);
                *lane += lum.max(0.0) as f64;
                *top = top.max(lum);
            }
        }
        for l in rest {
            let lum = luminance(*l);
            lanes[0] += lum.max(0.0) as f64;
            brightest[0] = brightest[0].max(lum);
        }
        let brightest = brightest.into_iter().fold(f32::NEG_INFINITY, f32::max);
        let sum = (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]);
        RowLight { power: sum * omega, omega: omega * row.len() as f64, brightest: brightest as f64 }
    }
}

/// A set of pixels, all in a few rows: a bit per pixel of those rows only, so that a 4k probe
/// with a small sun holds a few rows' worth rather than a mask over the whole probe.
#[derive(Clone)]
struct Mask {
    width: usize,
    /// Each row's place among the rows held, or `u32::MAX` for a row none of whose pixels
    /// can be in the set.
    slot: Vec<u32>,
    bits: Vec<u64>,
}

impl Mask {
    /// The empty set over pixel rows `rows` of a `w`×`h` image.
    fn over_rows(rows: &[usize], w: usize, h: usize) -> Mask {
        let mut slot = vec![u32::MAX; h];
        for (k, &y) in rows.iter().enumerate() {
            slot[y] = k as u32;
        }
        Mask { width: w, slot, bits: vec![0; (rows.len() * w).div_ceil(64)] }
    }

    /// The bit of pixel (`x`, `y`), if its row is held. The searches ask by (x, y), which they
    /// know: no division per neighbour.
    fn place_at(&self, x: usize, y: usize) -> Option<usize> {
        let slot = self.slot[y];
        (slot != u32::MAX).then(|| slot as usize * self.width + x)
    }

    fn contains_at(&self, (x, y): (usize, usize)) -> bool {
        self.place_at(x, y).is_some_and(|b| self.has(b))
    }

    /// Whether bit `b` (a [`Mask::place_at`]) is set.
    fn has(&self, b: usize) -> bool {
        self.bits[b / 64] & (1 << (b % 64)) != 0
    }

    /// Sets bit `b` (a [`Mask::place_at`]); true if it was not set.
    fn add(&mut self, b: usize) -> bool {
        let (word, bit) = (b / 64, 1u64 << (b % 64));
        let new = self.bits[word] & bit == 0;
        self.bits[word] |= bit;
        new
    }

    /// Adds pixel `i` (of a held row); true if it was not in the set.
    fn insert(&mut self, i: usize) -> bool {
        self.insert_at((i % self.width, i / self.width))
    }

    /// Adds pixel (`x`, `y`) (of a held row); true if it was not in the set.
    fn insert_at(&mut self, (x, y): (usize, usize)) -> bool {
        self.add(self.place_at(x, y).expect("a pixel of a held row"))
    }

    /// The empty set over the same rows.
    fn cleared(&self) -> Mask {
        Mask { width: self.width, slot: self.slot.clone(), bits: vec![0; self.bits.len()] }
    }
}

/// One cluster taken out of the probe.
struct Taken {
    /// Its excess over its ring background, in sub-pixels.
    source: PixelSource,
    /// What is left at each of its pixels.
    left: Vec<(usize, Rgb<f32>)>,
    info: SourceInfo,
}

/// One cluster's excess over its ring background, split into sub-pixels so that a normal's
/// horizon clips it finely, what it leaves at its pixels, and its report.
fn take_source(
    probe: &Probe,
    omega: &relume_probe::mapping::SolidAngles,
    cluster: &[usize],
    candidate: &Mask,
) -> Taken {
    let g = probe.geometry();
    let (w, h) = (g.width(), g.height());
    let image = probe.image();
    let rotation = probe.world_from_probe();
    let wraps = g.mapping() == relume_probe::Mapping::LatLong;
    let background = ring_mean(cluster, candidate, image, w, h, wraps);
    let mut power = [0.0f64; 3];
    let mut dir = glam::DVec3::ZERO;
    let mut cluster_omega = 0.0;
    let parts = subdivision(cluster.len());
    let k = parts as f32;
    let mut sources = PixelSource::with_capacity(cluster.len() * parts * parts);
    let mut left = Vec::with_capacity(cluster.len());
    for &i in cluster {
        let (x, y) = (i % w, i / w);
        let l = image.pixels()[i];
        let excess = [0, 1, 2].map(|c| (l[c] - background[c]).max(0.0));
        left.push((i, [0, 1, 2].map(|c| l[c] - excess[c])));
        let centre = g.direction_and_density(x as f32 + 0.5, y as f32 + 0.5);
        // One part is the pixel itself: its centre, already found.
        let subs = (parts > 1).then(|| g.sub_pixel_directions(x, y, parts));
        for &at in subs.as_deref().unwrap_or(std::slice::from_ref(&centre)) {
            let Some((d, density)) = at else { continue };
            let d = d.rotated(&rotation);
            let sub_omega = density / (k * k);
            sources.direction.push(d.vec().to_array());
            sources.solid_angle.push(sub_omega);
            for c in 0..3 {
                sources.vector[c].push(d.vec()[c] * sub_omega);
            }
            sources.radiance.push(excess);
        }
        for c in 0..3 {
            power[c] += excess[c] as f64 * omega.at_index(i);
        }
        if let Some((d, _)) = centre {
            let d = d.rotated(&rotation).vec();
            dir += glam::DVec3::new(d.x as f64, d.y as f64, d.z as f64) * omega.at_index(i);
        }
        cluster_omega += omega.at_index(i);
    }
    let direction = Direction::new(dir.as_vec3()).unwrap_or(Direction::Y);
    let info = SourceInfo { direction, solid_angle: cluster_omega, power, pixels: cluster.len() };
    Taken { source: sources, left, info }
}

/// 8-connected components of the marked pixels, `marked` in ascending order, each found from
/// its first pixel; lat-long maps wrap around in x.
fn components(marked: &[usize], set: &Mask, w: usize, h: usize, wraps: bool) -> Vec<Vec<usize>> {
    // A pixel is taken when it joins a component; only marked pixels are, so the same rows hold.
    let mut taken = set.cleared();
    let mut out = Vec::new();
    for &start in marked {
        if !taken.insert(start) {
            continue;
        }
        // The members in the order they join, with their (x, y) beside, so that no division
        // finds a member's neighbours.
        let (mut members, mut found) = (vec![start], vec![(start % w, start / w)]);
        let mut next = 0;
        while next < found.len() {
            let here = found[next];
            next += 1;
            for (x, y) in neighbours(here, w, h, wraps) {
                // `taken` holds the same rows as `set`, so one place serves both.
                let Some(b) = set.place_at(x, y) else { continue };
                if set.has(b) && taken.add(b) {
                    members.push(y * w + x);
                    found.push((x, y));
                }
            }
        }
        out.push(members);
    }
    out
}

/// The 8 neighbours of pixel (`x`, `y`), row by row from the one above on the left;
/// lat-long maps wrap around in x.
fn neighbours(
    (x, y): (usize, usize),
    w: usize,
    h: usize,
    wraps: bool,
) -> impl Iterator<Item = (usize, usize)> {
    let left = if x > 0 { Some(x - 1) } else { wraps.then(|| w - 1) };
    let right = if x + 1 < w { Some(x + 1) } else { wraps.then_some(0) };
    let (above, below) = (y.checked_sub(1), (y + 1 < h).then_some(y + 1));
    let at = |column: Option<usize>, row: Option<usize>| Some((column?, row?));
    // A fixed array rather than nested iterators: the searches ask for every member's.
    [
        at(left, above),
        at(Some(x), above),
        at(right, above),
        at(left, Some(y)),
        at(right, Some(y)),
        at(left, below),
        at(Some(x), below),
        at(right, below),
    ]
    .into_iter()
    .flatten()
}

/// Mean radiance of the unmarked pixels touching the cluster: its local background.
fn ring_mean(
    cluster: &[usize],
    marked: &Mask,
    image: &HdrImage,
    w: usize,
    h: usize,
    wraps: bool,
) -> Rgb<f32> {
    let mut sum = [0.0f64; 3];
    let mut count = 0usize;
    // A bit for each pixel of the rows about the cluster: every neighbour lies in them.
    let mut near = vec![false; h];
    for &i in cluster {
        let y = i / w;
        near[y.saturating_sub(1)..=(y + 1).min(h - 1)].fill(true);
    }
    let rows: Vec<usize> = (0..h).filter(|&y| near[y]).collect();
    let mut seen = Mask::over_rows(&rows, w, h);
    for &i in cluster {
        for at in neighbours((i % w, i / w), w, h, wraps) {
            if !marked.contains_at(at) && seen.insert_at(at) {
                let p = image.pixels()[at.1 * w + at.0];
                for c in 0..3 {
                    sum[c] += p[c].max(0.0) as f64;
                }
                count += 1;
            }
        }
    }
    if count == 0 {
        return [0.0; 3];
    }
    sum.map(|s| (s / count as f64) as f32)
}

impl Irradiance for HybridIrradiance {
    fn eval(&self, n: Direction) -> Rgb<f32> {
        crate::sh::clamp_counted(self.eval_unclamped(n), &self.clamped)
    }

    /// In blocks of normals, each the same bits as [`Irradiance::eval`]: the exact parts read
    /// each bucket once per block.
    fn eval_batch(&self, normals: &[Direction]) -> Vec<Rgb<f32>> {
        let per_block: Vec<Vec<Rgb<f32>>> = normals
            .par_chunks(crate::exact::NORMAL_BLOCK)
            .map(|block| {
                let values = self.unclamped_block(block);
                values.into_iter().map(|e| crate::sh::clamp_counted(e, &self.clamped)).collect()
            })
            .collect();
        per_block.concat()
    }

    fn clamp_count(&self) -> u64 {
        self.clamped.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Only an SH remainder rings: with an exact one, E is a sum of non-negative terms wherever
    /// the probe's pixels are non-negative, as for exact quadrature.
    fn negativity(&self, directions: &[Direction]) -> Option<crate::sh::Negativity> {
        if matches!(self.remainder, RemainderIrradiance::Exact(_)) {
            return None;
        }
        let values: Vec<Vec<Rgb<f64>>> =
            directions.par_chunks(crate::exact::NORMAL_BLOCK).map(|b| self.unclamped_block(b)).collect();
        Some(crate::sh::Negativity::of(values.into_iter().flatten()))
    }

    fn sources(&self) -> &[SourceInfo] {
        &self.info
    }
}

impl HybridIrradiance {
    /// [`HybridIrradiance::eval_unclamped`] for a block of normals, each the same bits as alone.
    fn unclamped_block(&self, normals: &[Direction]) -> Vec<Rgb<f64>> {
        use std::f64::consts::PI;
        let smooth: Vec<Rgb<f64>> = match &self.remainder {
            RemainderIrradiance::Sh(sh) => normals.iter().map(|n| sh.eval_unclamped(*n)).collect(),
            RemainderIrradiance::Exact(exact) => {
                exact.sum_block(normals).into_iter().map(|e| e.map(|c| c / PI)).collect()
            }
        };
        let direct = self.sources.sum_block(normals);
        smooth.into_iter().zip(direct).map(|(s, d)| [0, 1, 2].map(|c| s[c] + d[c] / PI)).collect()
    }

    /// E/π before clamping.
    pub fn eval_unclamped(&self, n: Direction) -> Rgb<f64> {
        self.unclamped_block(&[n])[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// A lat-long row's light, summed in lanes, is the plain sum and maximum over its
        /// pixels: the brightest wherever it falls, in a lane or in the pixels past the last four.
        #[test]
        fn a_latlong_row_has_its_pixels_light_and_brightest(
            row in prop::collection::vec(prop::array::uniform3(-0.5f32..4.0), 1..23),
            sun in 0usize..23,
        ) {
            let mut row = row;
            let at = sun % row.len();
            row[at] = [50.0, 60.0, 70.0];
            let omega = 0.003;
            let light = RowLight::latlong(&row, omega);
            let lum = |l: &Rgb<f32>| 0.2126 * l[0] as f64 + 0.7152 * l[1] as f64 + 0.0722 * l[2] as f64;
            let power: f64 = row.iter().map(|l| lum(l).max(0.0) * omega).sum();
            prop_assert_eq!(light.brightest, luminance(row[at]) as f64);
            prop_assert!((light.power - power).abs() <= 1e-6 * power, "{} against {}", light.power, power);
            prop_assert_eq!(light.omega, omega * row.len() as f64);
        }
    }
}
