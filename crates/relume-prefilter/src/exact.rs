//! The reference: brute-force quadrature over every probe pixel with its exact solid angle.

use relume_probe::par::prelude::*;
use relume_probe::{Direction, Probe};

use crate::samples::{Cells, PixelSource};
use crate::{Error, Irradiance, Rgb};

/// E/π(n) = (1/π) Σ_i L_i max(0, n·V_i), with V_i the pixel's vector solid angle.
pub struct ExactIrradiance {
    /// The sources' vector solid angles and radiance, one array per component, grouped by
    /// bucket; each bucket is padded with zero sources to a whole number of lanes.
    vector: [Vec<f32>; 3],
    channels: [Vec<f32>; 3],
    /// Runs of sources whose directions share a cube-map cell.
    buckets: Vec<Bucket>,
    /// Evaluations whose sum came out negative (a probe with negative pixels) and were clamped.
    clamped: std::sync::atomic::AtomicU64,
}

/// Sources are summed in f32 lanes, and the lanes join an f64 total every `BLOCK` sources,
/// which keeps the rounding error near 1e-7 for a million pixels. Four lanes fill one SSE
/// register per channel, the x86-64 baseline; eight spilled to the stack and ran at half speed.
const LANES: usize = 4;
const BLOCK: usize = 1024;

/// Sources per bucket to aim for: enough that a bucket's cone test costs little beside its sum,
/// few enough that the buckets the horizon cuts hold a small share of the sources.
const BUCKET_SOURCES: usize = 64;

/// A lat-long's cells per bucket edge: 64 cells, as [`BUCKET_SOURCES`] aims for.
const TILE: usize = 8;

/// Cube-map cells per face edge at most: 6 · 64² buckets, 1.4° cells, for the largest probes.
const MAX_CELLS: usize = 64;

/// A run of sources inside a cone. When the whole cone lies below the horizon of n, every term
/// max(0, n·V_i) is 0 and the run is skipped. When it lies wholly above, every term is n·V_i,
/// so the run's sum is n·Σ L_i V_i, one product with its moment. Only the runs the horizon
/// cuts are summed source by source: a band of a few degrees about the horizon.
struct Bucket {
    /// Its range in the arrays, a whole number of lanes long.
    start: usize,
    end: usize,
    axis: [f32; 3],
    /// sin of the cone's half-angle; 2 for cones wider than a hemisphere, which never skip.
    sin_half: f32,
    /// Σ L_i V_i per channel.
    moment: [[f64; 3]; 3],
}

/// The cube-map cell (face, row, column) of a direction, in `cells`² cells per face.
fn cell_of(v: [f32; 3], cells: usize) -> usize {
    let v = glam::Vec3::from(v);
    let m = v.abs().max_element();
    if !(m > 0.0 && m.is_finite()) {
        return 0;
    }
    let (face, s, t) = relume_probe::mapping::cube::face_coordinates(v);
    let index = |c: f32| (((c + 1.0) * 0.5 * cells as f32) as usize).min(cells - 1);
    (face * cells + index(s)) * cells + index(t)
}

fn unit(v: [f32; 3]) -> Option<[f32; 3]> {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (len > 0.0 && len.is_finite()).then(|| v.map(|c| c / len))
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The cell of a source that has none: an invalid pixel.
const NO_CELL: u16 = u16::MAX;

/// A cell holding more sources than this is cut into a finer grid of its own: compact bright
/// sources, split into sub-pixels, put thousands of sources into one or two cells, which every
/// normal whose horizon crosses them summed one by one.
const CROWDED: usize = 4 * BUCKET_SOURCES;

/// The finer grid over each crowded cell: `k × k` squares over the box its sources' face
/// coordinates span. Buckets are numbered cell by cell, a crowded cell's squares in turn.
struct Grids {
    /// Per cell: its first bucket, and for a crowded one its box (s0, t0, s1, t1) and k.
    first: Vec<usize>,
    fine: Vec<Option<([f32; 4], usize)>>,
    buckets: usize,
}

impl Grids {
    fn new(
        keys: &[u16],
        sizes: &[usize],
        source: &(impl Fn(usize) -> Option<([f32; 3], Rgb<f32>)> + Sync),
    ) -> Grids {
        let crowded = |k: u16| k != NO_CELL && sizes[k as usize] > CROWDED;
        let mut boxes =
            vec![[f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY]; sizes.len()];
        for (i, &k) in keys.iter().enumerate().filter(|(_, k)| crowded(**k)) {
            let Some((v, _)) = source(i) else { continue };
            let (_, s, t) = relume_probe::mapping::cube::face_coordinates(glam::Vec3::from(v));
            let b = &mut boxes[k as usize];
            *b = [b[0].min(s), b[1].min(t), b[2].max(s), b[3].max(t)];
        }
        let mut first = Vec::with_capacity(sizes.len());
        let mut fine = Vec::with_capacity(sizes.len());
        let mut buckets = 0;
        for (k, &n) in sizes.iter().enumerate() {
            first.push(buckets);
            let side = (n as f64 / BUCKET_SOURCES as f64).sqrt().ceil() as usize;
            let boxed = boxes[k][0] <= boxes[k][2];
            let grid = (n > CROWDED && boxed).then_some((boxes[k], side));
            buckets += grid.map_or(1, |(_, side)| side * side);
            fine.push(grid);
        }
        Grids { first, fine, buckets }
    }

    /// Sources per bucket.
    fn sizes(
        &self,
        keys: &[u16],
        cell_sizes: &[usize],
        source: &(impl Fn(usize) -> Option<([f32; 3], Rgb<f32>)> + Sync),
    ) -> Vec<usize> {
        let mut sizes = vec![0usize; self.buckets];
        for (k, &n) in cell_sizes.iter().enumerate().filter(|(k, _)| self.fine[*k].is_none()) {
            sizes[self.first[k]] = n;
        }
        for (i, &k) in keys.iter().enumerate().filter(|(_, k)| **k != NO_CELL) {
            if self.fine[k as usize].is_some() {
                let Some((v, _)) = source(i) else { continue };
                sizes[self.bucket(k, v)] += 1;
            }
        }
        sizes
    }

    /// The bucket of a source in cell `k` with vector `v`.
    fn bucket(&self, k: u16, v: [f32; 3]) -> usize {
        let k = k as usize;
        let Some((b, side)) = self.fine[k] else { return self.first[k] };
        let (_, s, t) = relume_probe::mapping::cube::face_coordinates(glam::Vec3::from(v));
        let square = |c: f32, lo: f32, hi: f32| {
            let at = if hi > lo { (c - lo) / (hi - lo) * side as f32 } else { 0.0 };
            (at.max(0.0) as usize).min(side - 1)
        };
        self.first[k] + square(s, b[0], b[2]) * side + square(t, b[1], b[3])
    }
}

/// The bucket of the `size` sources from `start`: their cone and their moment.
fn bucket(vector: &[Vec<f32>; 3], channels: &[Vec<f32>; 3], start: usize, size: usize) -> Bucket {
    let members = || (start..start + size).map(|i| [vector[0][i], vector[1][i], vector[2][i]]);
    let (axis, sin_half) = cone(members);
    let mut moment = [[0.0f64; 3]; 3];
    for (i, v) in (start..start + size).zip(members()) {
        for (c, m) in moment.iter_mut().enumerate() {
            for (mk, vk) in m.iter_mut().zip(v) {
                *mk += channels[c][i] as f64 * vk as f64;
            }
        }
    }
    let end = start + size.next_multiple_of(LANES);
    Bucket { start, end, axis, sin_half, moment }
}

/// The cone around the directions `members()` gives: its axis and the sine of its half-angle.
/// They are read twice, for the axis and then the angle, rather than held.
fn cone<I: Iterator<Item = [f32; 3]>>(members: impl Fn() -> I) -> ([f32; 3], f32) {
    let units = || members().filter_map(unit);
    let mean = units().fold([0.0f32; 3], |m, u| [m[0] + u[0], m[1] + u[1], m[2] + u[2]]);
    let Some(axis) = unit(mean) else { return ([0.0, 0.0, 1.0], 2.0) };
    // A zero vector contributes nothing whatever n is, so it does not widen the cone.
    let min_cos = units().map(|u| dot(axis, u)).fold(1.0f32, f32::min);
    let sin_half = if min_cos > 0.0 { (1.0 - min_cos * min_cos).max(0.0).sqrt() } else { 2.0 };
    (axis, sin_half)
}

impl ExactIrradiance {
    /// The exact evaluator over the probe averaged down by 2^`level` (0: every pixel).
    pub fn new(probe: &Probe, level: u32) -> Result<ExactIrradiance, Error> {
        if level > 0 {
            return Ok(ExactIrradiance::from_cells(&Cells::from_probe(probe, level)?));
        }
        // Every pixel goes straight into the buckets: no list of pixel sources is held beside
        // them, which would more than double the memory of a 4k probe.
        let pixels = crate::samples::PixelIntegrals::new(probe);
        Ok(ExactIrradiance::bucketed(pixels.len(), |i| pixels.get(i)))
    }

    /// The exact evaluator over given sources.
    pub fn from_source(source: PixelSource) -> ExactIrradiance {
        let v = |i: usize| [source.vector[0][i], source.vector[1][i], source.vector[2][i]];
        ExactIrradiance::bucketed(source.len(), |i| Some((v(i), source.radiance[i])))
    }

    /// The exact evaluator over a probe's cells. A lat-long's cells are already laid out by
    /// direction, so its buckets are 8 × 8 tiles of the grid of cells, with no
    /// cube projection of each source; other mappings' cells are bucketed as any sources are.
    pub fn from_cells(cells: &Cells) -> ExactIrradiance {
        let source = cells.source();
        let Some((columns, rows)) = cells.latlong_grid() else {
            return ExactIrradiance::from_source(source.clone());
        };
        let across = columns.div_ceil(TILE);
        let tile = |i: usize| {
            let block = cells.block(i);
            (block / columns / TILE) * across + (block % columns) / TILE
        };
        let mut sizes = vec![0usize; across * rows.div_ceil(TILE)];
        for i in 0..source.len() {
            sizes[tile(i)] += 1;
        }
        let v = |i: usize| [source.vector[0][i], source.vector[1][i], source.vector[2][i]];
        ExactIrradiance::laid_out(
            source.len(),
            sizes,
            |i, _| Some(tile(i)),
            |i| Some((v(i), source.radiance[i])),
        )
    }

    /// The evaluator over the `count` sources that `source(i)` gives as (V, L), or `None` for
    /// none. Each source is asked for twice: once for its cell, once to place it in its
    /// bucket, so that nothing but the bucketed arrays and a 2-byte cell per source is held.
    fn bucketed(
        count: usize,
        source: impl Fn(usize) -> Option<([f32; 3], Rgb<f32>)> + Sync,
    ) -> ExactIrradiance {
        let cells = ((count / (6 * BUCKET_SOURCES)) as f64).sqrt().clamp(1.0, MAX_CELLS as f64) as usize;
        let keys: Vec<u16> = (0..count)
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| source(i).map_or(NO_CELL, |(v, _)| cell_of(v, cells) as u16))
            .collect();
        let mut sizes = vec![0usize; 6 * cells * cells];
        for &k in keys.iter().filter(|&&k| k != NO_CELL) {
            sizes[k as usize] += 1;
        }
        let grids = Grids::new(&keys, &sizes, &source);
        let sizes = grids.sizes(&keys, &sizes, &source);
        let bucket_of = |i: usize, v: [f32; 3]| (keys[i] != NO_CELL).then(|| grids.bucket(keys[i], v));
        ExactIrradiance::laid_out(count, sizes, bucket_of, &source)
    }

    /// The evaluator with source `i` of vector `v` in bucket `bucket_of(i, v)` (`None`: left
    /// out), `sizes` sources per bucket.
    fn laid_out(
        count: usize,
        sizes: Vec<usize>,
        bucket_of: impl Fn(usize, [f32; 3]) -> Option<usize>,
        source: impl Fn(usize) -> Option<([f32; 3], Rgb<f32>)> + Sync,
    ) -> ExactIrradiance {
        // Each bucket starts on a whole lane; zero sources pad it and add exactly nothing.
        let mut starts = Vec::with_capacity(sizes.len());
        let mut total = 0;
        for &n in &sizes {
            starts.push(total);
            total += n.next_multiple_of(LANES);
        }
        let mut vector: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0; total]);
        let mut channels: [Vec<f32>; 3] = std::array::from_fn(|_| vec![0.0; total]);
        let mut cursor = starts.clone();
        for i in 0..count {
            let Some((v, l)) = source(i) else { continue };
            let Some(b) = bucket_of(i, v) else { continue };
            let at = cursor[b];
            cursor[b] += 1;
            for c in 0..3 {
                vector[c][at] = v[c];
                channels[c][at] = l[c];
            }
        }
        // The cones and moments of the buckets, side by side, in bucket order.
        let buckets = (0..sizes.len())
            .into_par_iter()
            .filter(|&k| sizes[k] > 0)
            .map(|k| bucket(&vector, &channels, starts[k], sizes[k]))
            .collect();
        ExactIrradiance { vector, channels, buckets, clamped: Default::default() }
    }

    /// Σ L_i max(0, n·V_i) per channel: E, not E/π.
    pub(crate) fn sum(&self, n: Direction) -> Rgb<f64> {
        self.sum_block(&[n])[0]
    }

    /// [`ExactIrradiance::sum`] for each of `normals` (at most [`NORMAL_BLOCK`] of them), each
    /// summed in exactly the order it would be alone: a bucket is read once for all of them.
    pub(crate) fn sum_block(&self, normals: &[Direction]) -> Vec<Rgb<f64>> {
        let mut sums: Vec<Sum> = normals.iter().map(|n| Sum::new(n.vec().to_array())).collect();
        for bucket in &self.buckets {
            for sum in &mut sums {
                // The margins keep rounding from misjudging a source that grazes the horizon.
                let height = dot(sum.n, bucket.axis);
                if height >= bucket.sin_half + 1e-4 {
                    sum.add_moment(&bucket.moment);
                } else if height >= -(bucket.sin_half + 1e-4) {
                    sum.add(self, bucket.start..bucket.end);
                }
            }
        }
        sums.into_iter().map(Sum::finish).collect()
    }
}

/// Normals summed together: each bucket's few hundred sources then come from cache for all but
/// the first, where one normal at a time streamed the whole probe from memory.
pub(crate) const NORMAL_BLOCK: usize = 8;

/// One normal's running sum: f32 lanes, the sources they hold, and the f64 total.
struct Sum {
    n: [f32; 3],
    lanes: [[f32; LANES]; 3],
    pending: usize,
    total: [f64; 3],
}

impl Sum {
    fn new(n: [f32; 3]) -> Sum {
        Sum { n, lanes: [[0.0; LANES]; 3], pending: 0, total: [0.0; 3] }
    }

    /// Adds the sources in `range`, flushing the lanes every [`BLOCK`] sources.
    fn add(&mut self, exact: &ExactIrradiance, range: std::ops::Range<usize>) {
        let mut start = range.start;
        while start < range.end {
            let end = (start + BLOCK - self.pending).min(range.end);
            accumulate(&mut self.lanes, &exact.vector, &exact.channels, start..end, self.n);
            self.pending += end - start;
            if self.pending >= BLOCK {
                flush(&mut self.lanes, &mut self.total);
                self.pending = 0;
            }
            start = end;
        }
    }

    /// Adds n·M per channel: a bucket wholly above the horizon.
    fn add_moment(&mut self, moment: &[[f64; 3]; 3]) {
        let n = self.n.map(|c| c as f64);
        for (t, m) in self.total.iter_mut().zip(moment) {
            *t += n[0] * m[0] + n[1] * m[1] + n[2] * m[2];
        }
    }

    fn finish(mut self) -> Rgb<f64> {
        flush(&mut self.lanes, &mut self.total);
        self.total
    }
}

/// Adds L_i max(0, n·V_i) for the sources in `range` (a whole number of lanes) to `lanes`.
fn accumulate(
    lanes: &mut [[f32; LANES]; 3],
    vector: &[Vec<f32>; 3],
    channels: &[Vec<f32>; 3],
    range: std::ops::Range<usize>,
    n: [f32; 3],
) {
    // Fixed-size chunks carry their length in the type: no bounds checks, so the lanes become
    // SIMD registers.
    let (cx, _) = vector[0][range.clone()].as_chunks::<LANES>();
    let (cy, _) = vector[1][range.clone()].as_chunks::<LANES>();
    let (cz, _) = vector[2][range.clone()].as_chunks::<LANES>();
    let (cr, _) = channels[0][range.clone()].as_chunks::<LANES>();
    let (cg, _) = channels[1][range.clone()].as_chunks::<LANES>();
    let (cb, _) = channels[2][range].as_chunks::<LANES>();
    let [mut ar, mut ag, mut ab] = *lanes;
    for (((x, y), z), ((r, g), b)) in cx.iter().zip(cy).zip(cz).zip(cr.iter().zip(cg).zip(cb)) {
        // One lane-wise step at a time, so that each becomes one vector instruction.
        let mut t = [0.0f32; LANES];
        for k in 0..LANES {
            t[k] = n[0] * x[k] + n[1] * y[k] + n[2] * z[k];
        }
        // A select rather than f32::max, whose NaN rule blocks vectorising; both give 0 for NaN.
        for v in &mut t {
            *v = if *v > 0.0 { *v } else { 0.0 };
        }
        for k in 0..LANES {
            ar[k] += t[k] * r[k];
            ag[k] += t[k] * g[k];
            ab[k] += t[k] * b[k];
        }
    }
    *lanes = [ar, ag, ab];
}

/// Moves the lanes into the f64 total.
fn flush(lanes: &mut [[f32; LANES]; 3], total: &mut [f64; 3]) {
    for (t, lane) in total.iter_mut().zip(lanes.iter_mut()) {
        *t += lane.iter().map(|&v| v as f64).sum::<f64>();
        *lane = [0.0; LANES];
    }
}

impl Irradiance for ExactIrradiance {
    /// The raw sum over the pixels, negative ones included, clamped at 0 only where the total
    /// is negative (and counted).
    fn eval(&self, n: Direction) -> Rgb<f32> {
        crate::sh::clamp_counted(self.sum(n).map(|e| e / std::f64::consts::PI), &self.clamped)
    }

    /// In blocks of eight normals, each the same bits as [`Irradiance::eval`].
    fn eval_batch(&self, normals: &[Direction]) -> Vec<Rgb<f32>> {
        let per_block: Vec<Vec<Rgb<f32>>> = normals
            .par_chunks(NORMAL_BLOCK)
            .map(|block| {
                let sums = self.sum_block(block);
                let scaled = sums.into_iter().map(|s| s.map(|e| e / std::f64::consts::PI));
                scaled.map(|e| crate::sh::clamp_counted(e, &self.clamped)).collect()
            })
            .collect();
        per_block.concat()
    }

    fn clamp_count(&self) -> u64 {
        self.clamped.load(std::sync::atomic::Ordering::Relaxed)
    }
}
