//! `auto`: the cheapest method whose measured error meets the asked tolerance, for this probe
//! and these normals.

use std::time::Instant;

use relume_probe::{Direction, Geometry, Probe};

use crate::hybrid::RemainderIrradiance;
use crate::metrics::{ErrorStats, compare, measure};
use crate::samples::{Cells, PixelSource};
use crate::{
    Error, ExactIrradiance, HybridIrradiance, HybridParams, Irradiance, McLookup, McParams, McSampling,
    Method, Remainder, ShIrradiance, Split, TableIrradiance, Window, build, split_lit,
};

/// One candidate that `auto` built and measured.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The method.
    pub method: Method,
    /// Its error against the reference on the validation normals.
    pub error: ErrorStats,
    /// Time to build it, in seconds; a hybrid's split, shared with the reference, is counted in
    /// [`Choice::reference_seconds`].
    pub build_seconds: f64,
    /// Time per evaluated normal, in seconds.
    pub eval_seconds_per_normal: f64,
}

impl Trial {
    /// Estimated seconds to build it and evaluate `normals` normals.
    pub fn cost(&self, normals: usize) -> f64 {
        self.build_seconds + self.eval_seconds_per_normal * normals as f64
    }
}

/// What `auto` chose, and everything it tried on the way.
pub struct Choice {
    /// The chosen evaluator.
    pub irradiance: Box<dyn Irradiance>,
    /// The winning trial.
    pub chosen: Trial,
    /// Whether the chosen method meets the tolerance (false only if nothing did and the exact
    /// method at level 0 was the last resort).
    pub meets_tolerance: bool,
    /// Every candidate in the order tried.
    pub tried: Vec<Trial>,
    /// Seconds spent on the reference, beyond reading the probe into cells.
    pub reference_seconds: f64,
    /// Seconds spent reading the probe into cells at the reference level, which the reference
    /// and every candidate built from cells share.
    pub read_seconds: f64,
    /// The level of the exact quadrature used as the reference.
    pub reference_level: u32,
}

/// The default cube-face size of a table: 6 · 32² = 6144 exact evaluations. Bilinear lookups
/// add 1.5% max (0.12% rms) to exact on kiara_1_dawn at 32, and 0.35% at 64: the error falls
/// with the square of the face size. `auto` tries faces from 32 to 64.
pub const TABLE_FACE: usize = 32;

/// Every method `auto` considers for a probe whose reference is exact quadrature at
/// `reference_level`: exact quadrature and its tables at the reference's level and the two
/// coarser ones, so that a 4k probe gets the same angular resolutions as a 1k one; and
/// quadrature over every pixel, with the split as well where that is the reference itself (a
/// probe under 2^16 pixels). On a small probe that is the cheapest way to meet any tolerance:
/// without it, a 64 × 32 probe went to Monte Carlo at 4096 samples, 3.5 s for a 128 × 64 map,
/// where quadrature over its 2048 pixels takes milliseconds.
pub fn candidates(reference_level: u32) -> Vec<Method> {
    let (finer, coarser) = (reference_level + 1, reference_level + 2);
    let mut out = Vec::new();
    for (order, window) in
        [(1, Window::None), (2, Window::None), (2, Window::Hann), (3, Window::Hann), (4, Window::Hann)]
    {
        out.push(Method::Sh { order, window });
    }
    let remainders = [Remainder::Sh(2), Remainder::Sh(4), Remainder::Exact(coarser), Remainder::Exact(finer)];
    for remainder in remainders {
        out.push(Method::Hybrid(HybridParams { remainder, ..HybridParams::default() }));
    }
    for (order, window) in [(6, Window::Hann), (8, Window::Hann)] {
        out.push(Method::Sh { order, window });
    }
    for samples in [256, 1024, 4096] {
        out.push(Method::Mc(McParams {
            samples,
            sampling: McSampling::Mis,
            lookup: McLookup::Point,
            ..McParams::default()
        }));
    }
    // The interpolation error falls with the square of the face, so faces grow in small steps.
    for face in [32, 40, 48, 64] {
        out.push(Method::Table { level: finer, face });
    }
    for level in [reference_level, reference_level.saturating_sub(1)] {
        out.push(Method::Table { level, face: 64 });
    }
    for level in [coarser, finer, 0] {
        out.push(Method::Exact { level });
    }
    if reference_level == 0 {
        let remainder = Remainder::Exact(0);
        out.push(Method::Hybrid(HybridParams { remainder, ..HybridParams::default() }));
    }
    out
}

/// A rough model of the seconds a method takes to build over `pixels` probe pixels and to
/// evaluate `normals` normals, fitted to this machine's measurements (`docs/methods.md`). It only
/// orders the candidates; `auto` measures the real cost of what it tries.
pub fn estimated_seconds(method: &Method, pixels: usize, normals: usize) -> f64 {
    let (p, n) = (pixels as f64, normals as f64);
    let sh = |order: usize| {
        let k = ((order + 1) * (order + 1)) as f64;
        let build = if order <= 2 { 6.5e-9 * p } else { 1.7e-9 * p * k };
        build + 4e-7 * n
    };
    let exact = |level: u32| 5e-9 * p + 1e-9 * p / 4f64.powi(level as i32) * n;
    match method {
        Method::Sh { order, .. } => sh(*order),
        Method::Exact { level } => exact(*level),
        Method::Hybrid(h) => {
            let remainder = match h.remainder {
                Remainder::Sh(order) => sh(order),
                Remainder::Exact(level) => exact(level),
            };
            2.3e-8 * p + remainder + 1e-6 * n
        }
        Method::Mc(m) => 3e-8 * p + 2.2e-7 * m.samples as f64 * n,
        Method::Table { level, face } => {
            5e-9 * p + 1e-9 * p / 4f64.powi(*level as i32) * (6 * face * face) as f64 + 5e-8 * n
        }
    }
}

/// The level of the exact quadrature behind the reference for `probe`: the coarsest that keeps
/// at least [`REFERENCE_CELLS`] cells (and divides a cube face), so 2 for a 1024 × 512 probe,
/// 1 from 2^16 pixels, 0 below, and 4 for a 4096 × 2048 one.
pub fn reference_level(probe: &Probe) -> u32 {
    let pixels = probe.image().pixels().len();
    let fits = |level: u32| (pixels >> (2 * level)) >= REFERENCE_CELLS;
    let mut level = 0;
    while level < 12 && fits(level + 1) && level_divides(probe, level + 1) {
        level += 1;
    }
    level
}

/// Whether quadrature at `level` can read `probe`: a cube's faces average into whole 2^level
/// blocks, so the face must be a multiple of it; the other mappings take any level.
fn level_divides(probe: &Probe, level: u32) -> bool {
    probe.geometry().face_size().is_none_or(|f| f % (1usize << level) == 0)
}

/// The coarsest level up to `wanted` that quadrature can read `probe` at: `wanted` itself but
/// on a cube whose face it does not divide (a face of 100 reads at level 2, not 4).
pub fn readable_level(probe: &Probe, wanted: u32) -> u32 {
    (0..=wanted).rev().find(|&level| level_divides(probe, level)).unwrap_or(0)
}

/// The level of exact quadrature `method` reads the probe at, if any.
fn quadrature_level(method: &Method) -> Option<u32> {
    match method {
        Method::Exact { level } | Method::Table { level, .. } => Some(*level),
        Method::Hybrid(HybridParams { remainder: Remainder::Exact(level), .. }) => Some(*level),
        _ => None,
    }
}

/// The reference averages the probe into no fewer cells than this: 4 × 4 blocks of a 1024 × 512
/// lat-long, blocks of about 1.4°. A larger probe gets larger blocks of the same angular size,
/// so that the reference costs the same at 4k as at 1k.
pub const REFERENCE_CELLS: usize = 1 << 14;

/// The reference every error estimate is measured against: the compact bright sources
/// integrated exactly at sub-pixel resolution, and the rest by exact quadrature at
/// [`reference_level`]. Averaging a small sun into 2×2 blocks moves its energy enough to matter
/// near its terminator; keeping it out of the blocks does not. Against exact level 0 on 1024
/// Fibonacci normals: 0.02% (Venice) and 0.06% (kiara_1_dawn) at level 2; 0.5% on a 384² mirror
/// ball of a sky with a 1.5° sun, where exact level 1 alone is 1.5% off.
pub fn reference(probe: &Probe) -> Result<HybridIrradiance, Error> {
    reference_from_cells(probe, &Cells::from_probe(probe, reference_level(probe))?)
}

/// [`reference()`] from `cells`, the probe read at [`reference_level`] by a caller that uses
/// them for more (the CLI's ringing check): the pixels are read once for both.
pub fn reference_from_cells(probe: &Probe, cells: &Cells) -> Result<HybridIrradiance, Error> {
    if cells.level() != reference_level(probe) {
        return Err(Error::parameter(
            "cells",
            format!("the reference reads cells at level {}, not {}", reference_level(probe), cells.level()),
        ));
    }
    let (split, changed, sources) = split_cells(probe, cells)?;
    // The remainder's cells are read from the probe's with the changed ones replaced: no copy.
    let exact = ExactIrradiance::from_changed_cells(cells, &changed);
    Ok(HybridIrradiance::from_parts(&split, sources, RemainderIrradiance::Exact(exact)))
}

/// The probe's split by the default hybrid parameters, from its `cells`; the cells the
/// remainder changes, with their new radiance; and the sources' evaluator: what the reference
/// and every hybrid candidate are made of.
fn split_cells(
    probe: &Probe,
    cells: &Cells,
) -> Result<(Split, Changed, std::sync::Arc<ExactIrradiance>), Error> {
    let split = split_lit(probe, &HybridParams::default(), cells.light())?;
    // The remainder differs from the probe only where the sources were: only those blocks
    // are summed again.
    let changed = cells.changed(probe, &split.changes)?;
    let sources = crate::hybrid::sources_irradiance(&split);
    Ok((split, changed, sources))
}

/// Cells and their new radiance, in ascending cell order.
type Changed = Vec<(usize, crate::Rgb<f32>)>;

/// The candidates worth trying on a probe, cheapest estimate first. Two kinds are left out
/// because they cannot win: hybrids when the probe has no compact source (they equal the plain
/// method), and a table with more than a quarter as many texels as there are normals to
/// evaluate (each texel is an exact evaluation, so it saves little and adds its interpolation
/// error).
pub fn plan(probe: &Probe, has_sources: bool, expected_normals: usize) -> Vec<Method> {
    let pixels = probe.image().pixels().len();
    let worth = |m: &Method| match m {
        Method::Hybrid(_) => has_sources,
        Method::Table { face, .. } => 4 * 6 * face * face <= expected_normals,
        _ => true,
    };
    // A cube whose face no coarser level divides (a face of 6 at level 2) cannot be read there.
    let readable = |m: &Method| quadrature_level(m).is_none_or(|level| level_divides(probe, level));
    let mut ordered: Vec<Method> =
        candidates(reference_level(probe)).into_iter().filter(|m| worth(m) && readable(m)).collect();
    let cost = |m: &Method| estimated_seconds(m, pixels, expected_normals);
    ordered.sort_by(|a, b| cost(a).total_cmp(&cost(b)));
    ordered
}

/// What every trial shares: the probe's split, and the probe read once into cells at the
/// reference level, with the cells its remainder changes. Exact candidates are coarser sums of
/// those cells and SH candidates are projected from them, so that no trial reads the probe's
/// pixels again.
struct Shared {
    split: Split,
    /// The split's sources' evaluator, for the reference and every hybrid.
    sources: std::sync::Arc<ExactIrradiance>,
    cells: Cells,
    /// The cells the remainder changes, with their new radiance: the remainder's cells are the
    /// probe's with these replaced, read through them rather than copied (0.9 ms for 32 768).
    changed: Changed,
    geometry: Geometry,
    /// The latest SH projection of the cells and of the remainder's cells. A lower order is a
    /// prefix of a higher one, bit for bit, so SH candidates share one projection.
    projections: [std::cell::RefCell<Vec<crate::Rgb<f64>>>; 2],
}

/// The cells that `changed` alters, as they are in `cells` and as they are after the change.
fn touched(cells: &Cells, changed: &[(usize, crate::Rgb<f32>)]) -> (PixelSource, PixelSource) {
    let a = cells.source();
    let (mut before, mut after) = (PixelSource::default(), PixelSource::default());
    for &(i, l) in changed.iter().filter(|&&(i, l)| a.radiance[i] != l) {
        for (out, l) in [(&mut before, a.radiance[i]), (&mut after, l)] {
            out.direction.push(a.direction[i]);
            out.solid_angle.push(a.solid_angle[i]);
            for c in 0..3 {
                out.vector[c].push(a.vector[c][i]);
            }
            out.radiance.push(l);
        }
    }
    (before, after)
}

/// Which cells of [`Shared`] an SH candidate projects.
#[derive(Clone, Copy)]
enum Part {
    Probe = 0,
    Rest = 1,
}

impl Shared {
    /// The shared parts, and the seconds spent reading the probe into cells.
    fn new(probe: &Probe) -> Result<(Shared, f64), Error> {
        let level = reference_level(probe);
        let t = Instant::now();
        let cells = Cells::from_probe(probe, level)?;
        let read = t.elapsed().as_secs_f64();
        let (split, changed, sources) = split_cells(probe, &cells)?;
        let (projections, geometry) = (Default::default(), *probe.geometry());
        Ok((Shared { cells, changed, split, sources, geometry, projections }, read))
    }

    /// [`reference()`], from the shared cells.
    fn reference(&self) -> HybridIrradiance {
        let exact = ExactIrradiance::from_changed_cells(&self.cells, &self.changed);
        HybridIrradiance::from_parts(&self.split, self.sources.clone(), RemainderIrradiance::Exact(exact))
    }

    /// The SH projection of `part` up to at least `order`. The remainder's is the probe's less
    /// what the sources took from the few cells they touch, so that it reads no cells itself.
    fn projection(&self, part: Part, order: usize) -> std::cell::Ref<'_, Vec<crate::Rgb<f64>>> {
        let cache = &self.projections[part as usize];
        if cache.borrow().len() < crate::sh::coefficient_count(order) {
            // Order 2 at least: the candidate after order 1 needs it, for little more.
            let order = order.max(2);
            let projection = match part {
                Part::Probe => crate::sh::project(self.cells.source(), order),
                Part::Rest => {
                    let whole = self.projection(Part::Probe, order);
                    let (before, after) = touched(&self.cells, &self.changed);
                    let (before, after) =
                        (crate::sh::project(&before, order), crate::sh::project(&after, order));
                    let n = crate::sh::coefficient_count(order);
                    (0..n).map(|k| [0, 1, 2].map(|c| whole[k][c] - before[k][c] + after[k][c])).collect()
                }
            };
            *cache.borrow_mut() = projection;
        }
        cache.borrow()
    }

    /// Exact quadrature at `level` over the probe's cells, with `changed` replaced.
    fn exact(&self, changed: &[(usize, crate::Rgb<f32>)], level: u32) -> Result<ExactIrradiance, Error> {
        Ok(ExactIrradiance::from_cells(&self.cells.coarsen_changed(changed, level, &self.geometry)?))
    }

    /// `method`, from the shared parts where it can be; a method they cannot give (Monte
    /// Carlo, a level finer than the cells) is built from the probe.
    fn build(&self, probe: &Probe, method: &Method) -> Result<Box<dyn Irradiance>, Error> {
        let level = self.cells.level();
        let sh = |part: Part, order: usize, window: Window| {
            ShIrradiance::new(&self.projection(part, order), order, window)
        };
        Ok(match method {
            Method::Exact { level: l } if *l >= level => Box::new(self.exact(&[], *l)?),
            Method::Table { level: l, face } if *l >= level => {
                Box::new(TableIrradiance::new(&self.exact(&[], *l)?, *face)?)
            }
            Method::Sh { order, window } if *order <= crate::sh::MAX_ORDER => {
                Box::new(sh(Part::Probe, *order, *window))
            }
            Method::Hybrid(h) if *h == HybridParams { remainder: h.remainder, ..HybridParams::default() } => {
                let remainder = match h.remainder {
                    Remainder::Exact(l) if l >= level => {
                        RemainderIrradiance::Exact(self.exact(&self.changed, l)?)
                    }
                    Remainder::Sh(order) if order <= crate::sh::MAX_ORDER => {
                        RemainderIrradiance::Sh(sh(Part::Rest, order, Window::None))
                    }
                    _ => return Ok(Box::new(HybridIrradiance::from_split(probe, &self.split, h.remainder)?)),
                };
                Box::new(HybridIrradiance::from_parts(&self.split, self.sources.clone(), remainder))
            }
            _ => build(probe, method)?,
        })
    }
}

/// Tries [`candidates`] from the cheapest estimate up, for `expected_normals` normals, and
/// returns the first whose maximum relative error over `validation` is at most `tolerance`
/// against [`reference()`]. If nothing meets the tolerance it falls back to exact quadrature at
/// level 0.
pub fn choose(
    probe: &Probe,
    tolerance: f64,
    validation: &[Direction],
    expected_normals: usize,
) -> Result<Choice, Error> {
    if tolerance.is_nan() || tolerance <= 0.0 {
        return Err(Error::parameter(
            "tolerance",
            format!("the tolerance must be positive, got {tolerance}"),
        ));
    }
    if validation.is_empty() {
        return Err(Error::parameter("validation", "auto needs at least one validation normal"));
    }
    let t0 = Instant::now();
    let (shared, read_seconds) = Shared::new(probe)?;
    let exact_reference = shared.reference();
    let reference = exact_reference.eval_batch(validation);
    let reference_seconds = t0.elapsed().as_secs_f64() - read_seconds;
    let mut tried = Vec::new();
    let mut best: Option<(Trial, Box<dyn Irradiance>)> = None;
    // Exact quadrature over every pixel, where it was tried and missed: the fallback, kept
    // rather than built twice (a 4k probe's takes 400 MiB and seconds).
    let mut every_pixel: Option<(Trial, Box<dyn Irradiance>)> = None;
    let mut terminators = None;
    // Candidates come cheapest first, so the first that meets the tolerance wins.
    for method in plan(probe, !shared.split.sources.is_empty(), expected_normals) {
        if sh_out_of_reach(&method, &tried, tolerance) {
            continue;
        }
        let t = Instant::now();
        let irradiance = shared.build(probe, &method)?;
        let build_seconds = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let values = irradiance.eval_batch(validation);
        let eval_seconds_per_normal = t.elapsed().as_secs_f64() / validation.len() as f64;
        let mut error = compare(&values, &reference);
        if error.rel_max <= tolerance {
            // Passing the screen is not enough: the error can peak between its normals.
            let screen = Screen { normals: validation, values: &values, reference: &reference };
            let rings = terminators.get_or_insert_with(|| Terminators::new(&shared.split, &exact_reference));
            error = confirm(rings, &exact_reference, irradiance.as_ref(), &screen);
        }
        let trial = Trial { method, error, build_seconds, eval_seconds_per_normal };
        tried.push(trial.clone());
        if error.rel_max <= tolerance {
            best = Some((trial, irradiance));
            break;
        }
        if trial.method == (Method::Exact { level: 0 }) {
            every_pixel = Some((trial, irradiance));
        }
    }
    let (chosen, irradiance, meets_tolerance) = match (best, every_pixel) {
        (Some((trial, irradiance)), _) => (trial, irradiance, true),
        (None, Some((trial, irradiance))) => (trial, irradiance, false),
        (None, None) => {
            let (trial, irradiance) = every_pixel_trial(probe, validation, &reference)?;
            tried.push(trial.clone());
            let meets = trial.error.rel_max <= tolerance;
            (trial, irradiance, meets)
        }
    };
    let reference_level = reference_level(probe);
    Ok(Choice {
        irradiance,
        chosen,
        meets_tolerance,
        tried,
        reference_seconds,
        read_seconds,
        reference_level,
    })
}

/// Exact quadrature over every pixel of `probe`, measured on `validation` against the
/// `reference` values there: the last resort when no candidate met the tolerance.
fn every_pixel_trial(
    probe: &Probe,
    validation: &[Direction],
    reference: &[crate::Rgb<f32>],
) -> Result<(Trial, Box<dyn Irradiance>), Error> {
    let t = Instant::now();
    let irradiance: Box<dyn Irradiance> = Box::new(ExactIrradiance::new(probe, 0)?);
    let build_seconds = t.elapsed().as_secs_f64();
    let error = measure(irradiance.as_ref(), validation, reference);
    let trial =
        Trial { method: Method::Exact { level: 0 }, error, build_seconds, eval_seconds_per_normal: 0.0 };
    Ok((trial, irradiance))
}

/// A candidate's values on the validation normals, and the reference's there.
#[derive(Clone, Copy)]
struct Screen<'a> {
    normals: &'a [Direction],
    values: &'a [crate::Rgb<f32>],
    reference: &'a [crate::Rgb<f32>],
}

/// The most that doubling an SH order has cut `auto`'s measured error on the shared probes:
/// 1.6–2.5× from order 2 to 4 and from 4 to 8, with the same window, and 1.65–3.2× for a
/// hybrid's SH remainder from order 2 to 4 (3.2× on the mirror ball, 2.5× or less on the rest).
const SH_DOUBLING_GAIN: f64 = 2.5;

/// Whether `method` is SH, or a hybrid with an SH remainder, of an order that cannot meet
/// `tolerance`, judged by a lower order of the same kind already tried: its error divided by
/// twice [`SH_DOUBLING_GAIN`] per doubling of the order is still above the tolerance. A wrong
/// skip costs only time: a dearer candidate meets the tolerance instead. Exact levels get no
/// such rule: one level finer cut the error of a generated sky with a 1.7° sun 9.5×, as the
/// cells came to resolve the sun.
fn sh_out_of_reach(method: &Method, tried: &[Trial], tolerance: f64) -> bool {
    let Some((kind, order)) = sh_series(method) else { return false };
    tried.iter().any(|t| match sh_series(&t.method) {
        Some((k, lower)) if k == kind && (2..order).contains(&lower) => {
            let doublings = (order as f64 / lower as f64).log2();
            t.error.rel_max / (2.0 * SH_DOUBLING_GAIN).powf(doublings) > tolerance
        }
        _ => false,
    })
}

/// `method`'s SH series, as the method with its order left out, and its order.
fn sh_series(method: &Method) -> Option<(Method, usize)> {
    match method {
        Method::Sh { order, window } => Some((Method::Sh { order: 0, window: *window }, *order)),
        Method::Hybrid(h @ HybridParams { remainder: Remainder::Sh(order), .. }) => {
            Some((Method::Hybrid(HybridParams { remainder: Remainder::Sh(0), ..*h }), *order))
        }
        _ => None,
    }
}

/// The screen's worst normals whose neighbourhoods the confirmation searches.
const WORST: usize = 8;

/// Normals on each ring about a worst normal, and on each ring about a source's terminator.
const RING: usize = 8;
const TERMINATOR: usize = 32;

/// The error of a candidate that passed the screen, over the screen and the normals where its
/// error can peak between the screen's: rings about the screen's [`WORST`] normals, a third and
/// two thirds of the screen's spacing out, and each compact source's terminator, where E changes
/// fastest, with rings 1.5° to either side. On the shared 512 × 256 night probe, 256 normals
/// alone estimated 0.98% where the error over a 128 × 64 grid of normals is 3.2%.
fn confirm(
    terminators: &Terminators,
    reference: &HybridIrradiance,
    candidate: &dyn Irradiance,
    screen: &Screen,
) -> ErrorStats {
    let Screen { normals: screen, values, reference: screen_reference } = *screen;
    let spacing = (4.0 * std::f32::consts::PI / screen.len() as f32).sqrt();
    let mut worst: Vec<(f64, Direction)> = screen
        .iter()
        .zip(values.iter().zip(screen_reference))
        .map(|(n, (v, r))| {
            let (v, r) = (relume_probe::luminance(*v) as f64, relume_probe::luminance(*r) as f64);
            ((v - r).abs() / r.max(1e-30), *n)
        })
        .collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut extra = Vec::new();
    for (_, n) in worst.iter().take(WORST) {
        for radius in [spacing / 3.0, 2.0 * spacing / 3.0] {
            extra.extend(ring(n.vec(), radius.cos(), RING));
        }
    }
    let truth = [screen_reference, &reference.eval_batch(&extra), &terminators.reference].concat();
    let at_terminators = candidate.eval_batch(&terminators.normals);
    compare(&[values, &candidate.eval_batch(&extra), &at_terminators].concat(), &truth)
}

/// Each compact source's terminator and the rings 1.5° to either side, with the reference's
/// values there: the same for every candidate, so evaluated once.
struct Terminators {
    normals: Vec<Direction>,
    reference: Vec<crate::Rgb<f32>>,
}

impl Terminators {
    fn new(split: &Split, reference: &HybridIrradiance) -> Terminators {
        let normals: Vec<Direction> = split
            .info
            .iter()
            .flat_map(|source| {
                [-1.5f32, 0.0, 1.5]
                    .map(|offset| ring(source.direction.vec(), offset.to_radians().sin(), TERMINATOR))
            })
            .flatten()
            .collect();
        let reference = reference.eval_batch(&normals);
        Terminators { normals, reference }
    }
}

/// `count` directions d with d·axis = `cos`, evenly spaced about `axis`.
fn ring(axis: glam::Vec3, cos: f32, count: usize) -> impl Iterator<Item = Direction> {
    let (u, v) = axis.any_orthonormal_pair();
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    (0..count).filter_map(move |k| {
        let phi = std::f32::consts::TAU * k as f32 / count as f32;
        Direction::new(axis * cos + (u * phi.cos() + v * phi.sin()) * sin)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use relume_probe::{HdrImage, Mapping, Rotation};

    /// A lat-long sky with a sun the split takes out.
    fn sunny() -> Probe {
        sunny_of(128)
    }

    /// [`sunny`], `width` pixels across.
    fn sunny_of(width: usize) -> Probe {
        let g = Geometry::new(Mapping::LatLong, width, width / 2).unwrap();
        let sun = glam::Vec3::new(0.3, 0.8, -0.5).normalize();
        let image = HdrImage::from_fn(width, width / 2, |x, y| {
            let d = g.pixel_direction(x, y).unwrap().vec();
            let s = if d.angle_between(sun) < 0.06 { 5000.0 } else { 0.0 };
            [0.2 + 0.5 * d.y.max(0.0) + s, 0.3 + s, 0.4 + 0.1 * d.x.abs() + s]
        });
        Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap()
    }

    /// The remainder's projection comes from the probe's, less what the sources took: it must be
    /// the projection of the remainder's own cells.
    #[test]
    fn the_remainder_s_projection_is_that_of_its_cells() {
        let (shared, _) = Shared::new(&sunny()).unwrap();
        assert!(!shared.split.sources.is_empty(), "the sun is a source");
        for order in [2, 4] {
            let derived = shared.projection(Part::Rest, order).clone();
            let direct = crate::sh::project(shared.cells.replaced(&shared.changed).source(), order);
            let scale = direct.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for (k, (a, b)) in derived.iter().zip(&direct).enumerate() {
                for c in 0..3 {
                    assert!(
                        (a[c] - b[c]).abs() <= 1e-9 * scale,
                        "order {order}, coefficient {k}: {a:?} against {b:?}"
                    );
                }
            }
        }
    }

    /// A small probe meets the tolerance by quadrature, at worst over every pixel, the
    /// cheapest way to meet any tolerance there, and no Monte Carlo is tried: at 64 × 32, for
    /// a 128 × 64 map, it chose 4096 samples, 3.5 s where quadrature took 6 ms, and an 8 × 4
    /// probe took 0.12 s in trials.
    #[test]
    fn a_small_probe_is_integrated_and_not_sampled() {
        // A sun in one pixel, 2 · 10⁴ times the sky, whose terminator only sub-pixels resolve;
        // then five more, past the split's four sources, which only whole pixels keep in place:
        // the split with quadrature over every pixel, the reference itself, is what meets.
        let mut image = sunny_of(64).image().clone();
        image.set(40, 9, [2e4; 3]);
        let one_pixel = Probe::new(image.clone(), Mapping::LatLong, Rotation::IDENTITY).unwrap();
        for (x, y) in [(5, 12), (20, 20), (33, 6), (50, 25), (60, 14)] {
            image.set(x, y, [1e4; 3]);
        }
        let six = Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
        for (width, probe) in
            [8, 16, 64].map(|w| (w, sunny_of(w))).into_iter().chain([(64, one_pixel), (64, six)])
        {
            let choice = choose(&probe, 0.01, &crate::metrics::fibonacci(256), 128 * 64).unwrap();
            assert!(choice.meets_tolerance, "{width}: {}", choice.chosen.method.label());
            let sampled = choice.tried.iter().find(|t| matches!(t.method, Method::Mc(_)));
            assert!(sampled.is_none(), "{width}: tried {:?}", sampled.map(|t| t.method.label()));
        }
    }

    fn trial(method: Method, rel_max: f64) -> Trial {
        let error = ErrorStats { rel_max, ..ErrorStats::default() };
        Trial { method, error, build_seconds: 0.0, eval_seconds_per_normal: 0.0 }
    }

    /// An SH candidate is skipped only when a lower order of its own series missed the
    /// tolerance by more than twice the most a doubling of the order has gained.
    #[test]
    fn an_sh_candidate_is_skipped_only_when_its_series_cannot_reach_the_tolerance() {
        let hybrid = |remainder| Method::Hybrid(HybridParams { remainder, ..HybridParams::default() });
        let sh = |order| Method::Sh { order, window: Window::Hann };
        let skip = |method: &Method, tried: Trial| sh_out_of_reach(method, &[tried], 0.01);
        // Doubling the order gains at most 2.5×, twice that is 5×.
        assert!(skip(&hybrid(Remainder::Sh(4)), trial(hybrid(Remainder::Sh(2)), 0.051)));
        assert!(!skip(&hybrid(Remainder::Sh(4)), trial(hybrid(Remainder::Sh(2)), 0.049)));
        assert!(skip(&sh(4), trial(sh(2), 0.051)));
        assert!(skip(&sh(8), trial(sh(2), 0.26)));
        assert!(!skip(&sh(8), trial(sh(2), 0.24)));
        assert!(!skip(&sh(2), trial(sh(4), 1.0)), "a higher order says nothing of a lower one");
        assert!(!skip(&sh(4), trial(sh(1), 1.0)), "order 1 says little of order 2");
        assert!(!skip(&sh(4), trial(Method::Sh { order: 2, window: Window::None }, 1.0)));
        assert!(!skip(&hybrid(Remainder::Sh(4)), trial(sh(2), 1.0)), "plain SH is another series");
        assert!(!skip(&sh(4), trial(hybrid(Remainder::Sh(2)), 1.0)));
        assert!(!skip(&hybrid(Remainder::Exact(2)), trial(hybrid(Remainder::Exact(3)), 1.0)));
        assert!(!skip(&Method::Exact { level: 2 }, trial(Method::Exact { level: 3 }, 1.0)));
    }
}
