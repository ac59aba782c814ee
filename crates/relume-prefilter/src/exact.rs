//! The reference: brute-force quadrature over every probe pixel with its exact solid angle.

use relume_probe::par::prelude::*;
use relume_probe::{Direction, Probe};
use wide::{CmpGt, CmpLt, f32x4};

use crate::samples::{Cells, PixelSource};
use crate::{Error, Irradiance, Rgb};

/// E/π(n) = (1/π) Σ_i L_i max(0, n·V_i), with V_i the pixel's vector solid angle.
pub struct ExactIrradiance {
    /// The sources' vector solid angles and radiance, grouped by bucket, a lane's worth of
    /// sources to a pack; each bucket is padded with zero sources to whole packs.
    packs: Vec<Pack>,
    /// Runs of sources in one cone: a cube-map cell's, a square of a crowded cell's, or a
    /// lat-long's tile of cells.
    buckets: Vec<Bucket>,
    /// Runs of consecutive buckets inside one cone: a group the horizon misses is settled
    /// without testing its buckets.
    groups: Vec<Group>,
    /// Evaluations whose sum came out negative (a probe with negative pixels) and were clamped.
    clamped: std::sync::atomic::AtomicU64,
}

/// Sources are summed in f32 lanes, and the lanes join an f64 total every `BLOCK` sources,
/// which keeps the rounding error near 1e-7 for a million pixels. Four lanes fill one SSE
/// register per channel, the x86-64 baseline; eight spilled to the stack and ran at half speed.
const LANES: usize = 4;
const BLOCK: usize = 1024;

/// Sources per bucket to aim for: enough that a bucket's cone test costs little beside its sum,
/// few enough that the buckets the horizon cuts hold a small share of the sources. With 64,
/// exact quadrature over venice_sunset 1k's pixels took 227 ms, with 128 173 ms, and its
/// buckets' cones and moments (104 B each) were 13 MiB of a 4k probe's peak rather than 6.5.
const BUCKET_SOURCES: usize = 128;

/// A lat-long's cells per bucket edge: 64 cells, and 2 × 2 buckets to a group, whose cone and
/// moment settle its 256 cells where the horizon misses it; where it cuts a group, only the
/// buckets it cuts are summed cell by cell. With 4 × 4 tiles a normal tested the cones of more
/// groups and tiles than it summed cells. Baking 128 × 64 normals from 32 768 cells took
/// 11–14 ms with 8 × 8 tiles and 15–19 ms with 4 × 4 (2 × 2: 39 ms; 16 × 16: 15 ms).
const TILE: usize = 8;

/// Sources found side by side before they are placed: 640 KiB of them.
const PLACE_RUN: usize = 1 << 14;

/// A source found and bucketed: its bucket, vector solid angle and radiance.
type Placed = (usize, [f32; 3], Rgb<f32>);

/// Cube-map cells per face edge at most: 6 · 64² buckets, 1.4° cells, for the largest probes.
const MAX_CELLS: usize = 64;

/// [`LANES`] sources: each component of their vectors and radiances side by side, so that one
/// slice of packs feeds the lanes where six separate arrays each cost a bounds check per run.
#[derive(Clone, Copy, Default)]
struct Pack {
    vector: [[f32; LANES]; 3],
    radiance: [[f32; LANES]; 3],
}

/// `count` packs of zero sources, written side by side: a fresh page faults in as it is first
/// written, and this machine took about 3 µs a page, which a serial fill paid on one thread
/// (exact quadrature over a 4096 × 2048 probe's pixels: 200 MiB of packs, 0.15 s).
fn zero_packs(count: usize) -> Vec<Pack> {
    (0..count).into_par_iter().map(|_| Pack::default()).collect()
}

/// A run of sources inside a cone. When the whole cone lies below the horizon of n, every term
/// max(0, n·V_i) is 0 and the run is skipped. When it lies wholly above, every term is n·V_i,
/// so the run's sum is n·Σ L_i V_i, one product with its moment. Only the runs the horizon
/// cuts are summed source by source: a band of a few degrees about the horizon.
#[derive(Clone, Copy)]
struct Bucket {
    /// Its range of sources, a whole number of packs long.
    start: usize,
    end: usize,
    axis: [f32; 3],
    /// sin of the cone's half-angle; 2 for cones wider than a hemisphere, which never skip.
    sin_half: f32,
    /// Σ L_i V_i per channel.
    moment: [[f64; 3]; 3],
}

/// Consecutive buckets, `buckets`, with the cone and moment of all their sources.
struct Group {
    buckets: std::ops::Range<usize>,
    cone: Bucket,
}

/// Where a cone lies from a normal's horizon.
enum Side {
    Below,
    Above,
    Across,
}

impl Bucket {
    fn side(&self, n: [f32; 3]) -> Side {
        // The margins keep rounding from misjudging a source that grazes the horizon.
        let height = dot(n, self.axis);
        if height >= self.sin_half + 1e-4 {
            Side::Above
        } else if height >= -(self.sin_half + 1e-4) {
            Side::Across
        } else {
            Side::Below
        }
    }
}

/// Where a source falls on the cube: its cell (face, row, column) in `cells`² cells per face,
/// and its face coordinates, which place it in a crowded cell's squares.
#[derive(Clone, Copy)]
struct Spot {
    cell: u16,
    s: f32,
    t: f32,
}

impl Spot {
    /// The spot of vector `v`; a zero or non-finite one is put in cell 0.
    fn of(v: [f32; 3], cells: usize) -> Spot {
        let v = glam::Vec3::from(v);
        let (face, s, t) = relume_probe::mapping::cube::face_coordinates(v);
        let m = v.abs().max_element();
        if !(m > 0.0 && m.is_finite()) {
            return Spot { cell: 0, s, t };
        }
        let index = |c: f32| (((c + 1.0) * 0.5 * cells as f32) as usize).min(cells - 1);
        Spot { cell: ((face * cells + index(s)) * cells + index(t)) as u16, s, t }
    }
}

/// Cube cells per face edge for `count` sources: about [`BUCKET_SOURCES`] to a cell.
fn cells_for(count: usize) -> usize {
    ((count / (6 * BUCKET_SOURCES)) as f64).sqrt().clamp(1.0, MAX_CELLS as f64) as usize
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
    /// The grids over the cells `sizes` counts, each source `i` of cell `keys[i]` falling on
    /// `spot(i)`.
    fn new(keys: &[u16], sizes: &[usize], spot: &(impl Fn(usize) -> Option<Spot> + Sync)) -> Grids {
        let crowded = |k: u16| k != NO_CELL && sizes[k as usize] > CROWDED;
        let mut boxes =
            vec![[f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY]; sizes.len()];
        for (i, &k) in keys.iter().enumerate().filter(|(_, k)| crowded(**k)) {
            let Some(Spot { s, t, .. }) = spot(i) else { continue };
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
        spot: &(impl Fn(usize) -> Option<Spot> + Sync),
    ) -> Vec<usize> {
        let mut sizes = vec![0usize; self.buckets];
        for (k, &n) in cell_sizes.iter().enumerate().filter(|(k, _)| self.fine[*k].is_none()) {
            sizes[self.first[k]] = n;
        }
        for (i, &k) in keys.iter().enumerate().filter(|(_, k)| **k != NO_CELL) {
            if self.fine[k as usize].is_some() {
                let Some(spot) = spot(i) else { continue };
                sizes[self.bucket(spot)] += 1;
            }
        }
        sizes
    }

    /// The bucket of a source at `spot`.
    fn bucket(&self, Spot { cell, s, t }: Spot) -> usize {
        let k = cell as usize;
        let Some((b, side)) = self.fine[k] else { return self.first[k] };
        let square = |c: f32, lo: f32, hi: f32| {
            let at = if hi > lo { (c - lo) / (hi - lo) * side as f32 } else { 0.0 };
            (at.max(0.0) as usize).min(side - 1)
        };
        self.first[k] + square(s, b[0], b[2]) * side + square(t, b[1], b[3])
    }
}

/// A lat-long's grid of cells cut into [`TILE`] × [`TILE`] tiles, each a bucket, numbered
/// group by group: a group is 2 × 2 tiles, numbered row by row.
struct LatLongTiles {
    columns: usize,
    rows: usize,
    /// Groups per row of groups.
    across: usize,
}

impl LatLongTiles {
    fn new(columns: usize, rows: usize) -> LatLongTiles {
        LatLongTiles { columns, rows, across: columns.div_ceil(2 * TILE) }
    }

    /// Buckets, the empty tiles past the grid's edge among them.
    fn count(&self) -> usize {
        4 * self.across * self.rows.div_ceil(2 * TILE)
    }

    /// The rows and columns of cells that tile `k` covers.
    fn spans(&self, k: usize) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let (group, within) = (k / 4, k % 4);
        let row = (group / self.across) * 2 + within / 2;
        let column = (group % self.across) * 2 + within % 2;
        let span = |t: usize, n: usize| (t * TILE).min(n)..((t + 1) * TILE).min(n);
        (span(row, self.rows), span(column, self.columns))
    }

    fn size(&self, k: usize) -> usize {
        let (rows, columns) = self.spans(k);
        rows.len() * columns.len()
    }

    /// The cells of tile `k`, row by row: ascending.
    fn cells(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        let (rows, columns) = self.spans(k);
        rows.flat_map(move |r| columns.clone().map(move |c| r * self.columns + c))
    }
}

/// The bucket of the `size` sources from `start` (a whole pack): their cone and their moment.
/// The cone's axis is the mean of the sources' unit directions; a zero vector has none, and
/// contributes nothing whatever n is, so it does not widen the cone.
fn bucket(packs: &[Pack], start: usize, size: usize) -> Bucket {
    let packs = &packs[start / LANES..(start + size).div_ceil(LANES)];
    // Each pack's unit directions, kept for the cone's angle: the divisions cost the most. The
    // padding of the last pack is zero vectors, which have none.
    let units: Vec<([f32x4; 3], f32x4)> = packs.iter().map(units).collect();
    let mut mean = [0.0f32; 3];
    let mut moment = [[0.0f64; 3]; 3];
    // Source by source, in order, as they were summed one at a time.
    for (p, (pack, (u, valid))) in packs.iter().zip(&units).enumerate() {
        let (u, valid) = (u.map(f32x4::to_array), valid.move_mask());
        for lane in 0..(size - p * LANES).min(LANES) {
            if valid & (1 << lane) != 0 {
                mean = [0, 1, 2].map(|k| mean[k] + u[k][lane]);
            }
            for (m, l) in moment.iter_mut().zip(&pack.radiance) {
                for (mk, v) in m.iter_mut().zip(&pack.vector) {
                    *mk += l[lane] as f64 * v[lane] as f64;
                }
            }
        }
    }
    let end = start + size.next_multiple_of(LANES);
    let Some(axis) = unit(mean) else {
        return Bucket { start, end, axis: [0.0, 0.0, 1.0], sin_half: 2.0, moment };
    };
    let spread = axis.map(f32x4::splat);
    let mut min_cos = f32x4::ONE;
    for ([x, y, z], valid) in units {
        let cos = spread[0] * x + spread[1] * y + spread[2] * z;
        min_cos = min_cos.fast_min(valid.blend(cos, f32x4::ONE));
    }
    let min_cos = min_cos.to_array().into_iter().fold(1.0f32, f32::min);
    let sin_half = if min_cos > 0.0 { (1.0 - min_cos * min_cos).max(0.0).sqrt() } else { 2.0 };
    Bucket { start, end, axis, sin_half, moment }
}

/// The unit directions of a pack's four sources, and a mask of the lanes that have one: the
/// bits [`unit`] gives, four at a time, since IEEE division and square root round alike.
fn units(pack: &Pack) -> ([f32x4; 3], f32x4) {
    let [x, y, z] = pack.vector.map(f32x4::new);
    let len = (x * x + y * y + z * z).sqrt();
    let valid = len.cmp_gt(f32x4::ZERO) & len.cmp_lt(f32x4::splat(f32::INFINITY));
    ([x / len, y / len, z / len], valid)
}

/// The groups of consecutive bucket numbers that start at `firsts` (ascending, from 0), of
/// `sizes` sources each: the buckets they hold (empty ones are not kept), and the cone and
/// moment of all their sources.
fn groups(buckets: &[Bucket], sizes: &[usize], firsts: &[usize]) -> Vec<Group> {
    let mut groups = Vec::with_capacity(firsts.len());
    let mut first = 0;
    let ends = firsts.iter().skip(1).copied().chain([sizes.len()]);
    for numbers in firsts.iter().zip(ends).map(|(&a, b)| &sizes[a..b]) {
        let held = numbers.iter().filter(|&&n| n > 0).count();
        if held == 0 {
            continue;
        }
        let members = &buckets[first..first + held];
        let cone = match members {
            [one] => *one,
            _ => {
                let (start, end) = (members[0].start, members[held - 1].end);
                let (axis, sin_half) = enclosing(members);
                let mut moment = [[0.0f64; 3]; 3];
                for b in members {
                    for (m, bm) in moment.iter_mut().zip(&b.moment) {
                        for (mk, bk) in m.iter_mut().zip(bm) {
                            *mk += bk;
                        }
                    }
                }
                Bucket { start, end, axis, sin_half, moment }
            }
        };
        groups.push(Group { buckets: first..first + held, cone });
        first += held;
    }
    groups
}

/// The cone around `cones`: their mean axis, and the farthest any of them reaches from it.
/// Looser than the cone around their sources, and far cheaper to find.
fn enclosing(cones: &[Bucket]) -> ([f32; 3], f32) {
    const WIDE: ([f32; 3], f32) = ([0.0, 0.0, 1.0], 2.0);
    if cones.iter().any(|c| c.sin_half > 1.0) {
        return WIDE;
    }
    let sum = cones.iter().fold([0.0f32; 3], |m, c| [m[0] + c.axis[0], m[1] + c.axis[1], m[2] + c.axis[2]]);
    let Some(axis) = unit(sum) else { return WIDE };
    let reach = cones
        .iter()
        .map(|c| dot(axis, c.axis).clamp(-1.0, 1.0).acos() + c.sin_half.asin())
        .fold(0.0f32, f32::max);
    if reach < std::f32::consts::FRAC_PI_2 { (axis, reach.sin()) } else { WIDE }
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
        let cells = cells_for(pixels.len());
        Ok(ExactIrradiance::bucketed(pixels.len(), |i| pixels.get(i), |_, v| Spot::of(v, cells)))
    }

    /// The exact evaluator over given sources.
    pub fn from_source(source: PixelSource) -> ExactIrradiance {
        ExactIrradiance::from_sources(std::slice::from_ref(&source))
    }

    /// The exact evaluator over the sources of every list in `lists`, one list after another:
    /// the same as over their concatenation, without a copy of them.
    pub fn from_sources(lists: &[PixelSource]) -> ExactIrradiance {
        let starts: Vec<usize> =
            lists.iter().scan(0, |n, l| Some(std::mem::replace(n, *n + l.len()))).collect();
        let count = lists.iter().map(PixelSource::len).sum();
        let at = |i: usize| {
            let k = starts.partition_point(|&s| s <= i) - 1;
            (&lists[k], i - starts[k])
        };
        let v = |i: usize| {
            let (list, j) = at(i);
            [list.vector[0][j], list.vector[1][j], list.vector[2][j]]
        };
        // Each source's spot is found once and kept: a list of sources is small beside a
        // probe's pixels, and a crowded cell's sources were projected five times each.
        let cells = cells_for(count);
        let spots: Vec<Spot> = (0..count).into_par_iter().map(|i| Spot::of(v(i), cells)).collect();
        let radiance = |i: usize| {
            let (list, j) = at(i);
            list.radiance[j]
        };
        ExactIrradiance::bucketed(count, |i| Some((v(i), radiance(i))), |i, _| spots[i])
    }

    /// The exact evaluator over a probe's cells. A lat-long's cells are already laid out by
    /// direction, so its buckets are 8 × 8 tiles of the grid of cells, grouped 2 × 2, with no
    /// cube projection of each source; other mappings' cells are bucketed as any sources are.
    pub fn from_cells(cells: &Cells) -> ExactIrradiance {
        ExactIrradiance::from_changed_cells(cells, &[])
    }

    /// [`ExactIrradiance::from_cells`] over `cells` with some radiances replaced: `changed` as
    /// (cell, radiance) in ascending cell order, as [`Cells::changed`] gives them. The same as
    /// over [`Cells::with_changes`], without a copy of every cell.
    pub fn from_changed_cells(cells: &Cells, changed: &[(usize, Rgb<f32>)]) -> ExactIrradiance {
        let source = cells.source();
        // Every block of a lat-long is a cell, in grid order; were one missing, the cells
        // would be bucketed as any sources are.
        let grid = cells.latlong_grid().filter(|&(columns, rows)| columns * rows == source.len());
        let Some((columns, rows)) = grid else {
            let mut source = source.clone();
            for &(k, l) in changed {
                source.radiance[k] = l;
            }
            return ExactIrradiance::from_source(source);
        };
        // A bit per cell finds the few changed ones without a search for every cell.
        let mut flagged = vec![0u64; source.len().div_ceil(64)];
        for &(k, _) in changed {
            flagged[k / 64] |= 1 << (k % 64);
        }
        let radiance = |i: usize| match flagged[i / 64] & (1 << (i % 64)) {
            0 => source.radiance[i],
            _ => changed.binary_search_by_key(&i, |&(k, _)| k).map_or(source.radiance[i], |j| changed[j].1),
        };
        let v = |i: usize| [0, 1, 2].map(|c| source.vector[c][i]);
        ExactIrradiance::tiled(&LatLongTiles::new(columns, rows), |i| (v(i), radiance(i)))
    }

    /// The evaluator over a lat-long's cells, bucketed by `tiles`, cell `i` being `cell(i)` as
    /// (V, L). Each tile gathers its cells, row by row, into its own packs and finds its cone
    /// and moment while they are in cache: the order within a bucket is the cells', as placing
    /// them one by one in cell order gave it, with no list of placements between (32 768 cells
    /// at two threads: 1.1 ms placed, 0.2 ms more for the cones).
    fn tiled(tiles: &LatLongTiles, cell: impl Fn(usize) -> ([f32; 3], Rgb<f32>) + Sync) -> ExactIrradiance {
        let sizes: Vec<usize> = (0..tiles.count()).map(|k| tiles.size(k)).collect();
        let mut packs = zero_packs(sizes.iter().map(|n| n.div_ceil(LANES)).sum());
        let mut rest = packs.as_mut_slice();
        let mut jobs = Vec::with_capacity(sizes.len());
        let mut start = 0;
        for (k, &n) in sizes.iter().enumerate() {
            let (mine, others) = rest.split_at_mut(n.div_ceil(LANES));
            jobs.push((k, start, mine));
            start += n.next_multiple_of(LANES);
            rest = others;
        }
        let buckets: Vec<Option<Bucket>> = jobs
            .into_par_iter()
            .map(|(k, start, mine)| {
                for (at, i) in tiles.cells(k).enumerate() {
                    let (v, l) = cell(i);
                    let pack = &mut mine[at / LANES];
                    for c in 0..3 {
                        pack.vector[c][at % LANES] = v[c];
                        pack.radiance[c][at % LANES] = l[c];
                    }
                }
                let n = sizes[k];
                (n > 0).then(|| Bucket {
                    start,
                    end: start + n.next_multiple_of(LANES),
                    ..bucket(mine, 0, n)
                })
            })
            .collect();
        let buckets: Vec<Bucket> = buckets.into_iter().flatten().collect();
        let firsts: Vec<usize> = (0..sizes.len()).step_by(4).collect();
        let groups = groups(&buckets, &sizes, &firsts);
        ExactIrradiance { packs, buckets, groups, clamped: Default::default() }
    }

    /// The evaluator over the `count` sources that `source(i)` gives as (V, L), or `None` for
    /// none, source `i` of vector `v` falling on `spot(i, v)` in [`cells_for`] cells a face
    /// edge. Each source is asked for at least twice: once for its cell, once to place it in
    /// its bucket, so that nothing but the bucketed arrays is held, and a 2-byte cell per
    /// source until the buckets' sizes are known.
    fn bucketed(
        count: usize,
        source: impl Fn(usize) -> Option<([f32; 3], Rgb<f32>)> + Sync,
        spot: impl Fn(usize, [f32; 3]) -> Spot + Sync,
    ) -> ExactIrradiance {
        let cells = cells_for(count);
        let spot_of = |i: usize| source(i).map(|(v, _)| spot(i, v));
        let keys: Vec<u16> = (0..count)
            .into_par_iter()
            .with_min_len(4096)
            .map(|i| spot_of(i).map_or(NO_CELL, |s| s.cell))
            .collect();
        let mut sizes = vec![0usize; 6 * cells * cells];
        for &k in keys.iter().filter(|&&k| k != NO_CELL) {
            sizes[k as usize] += 1;
        }
        let grids = Grids::new(&keys, &sizes, &spot_of);
        let sizes = grids.sizes(&keys, &sizes, &spot_of);
        let firsts = grids.first.clone();
        // Each source's bucket is found again as it is placed, side by side, rather than kept:
        // the keys are freed before the buckets are filled, the peak.
        drop(keys);
        let bucket_of = |i: usize, v: [f32; 3]| Some(grids.bucket(spot(i, v)));
        // A cube cell is a group: a crowded one's squares are settled at once where the horizon
        // misses the cell.
        ExactIrradiance::laid_out(count, (sizes, firsts), bucket_of, &source)
    }

    /// The evaluator with source `i` of vector `v` in bucket `bucket_of(i, v)` (`None`: left
    /// out), `sizes` sources per bucket, and groups of consecutive buckets from each of
    /// `firsts`. `bucket_of` and what it holds are dropped once the sources are placed, before
    /// the buckets' cones are found.
    fn laid_out(
        count: usize,
        (sizes, firsts): (Vec<usize>, Vec<usize>),
        bucket_of: impl Fn(usize, [f32; 3]) -> Option<usize> + Sync,
        source: impl Fn(usize) -> Option<([f32; 3], Rgb<f32>)> + Sync,
    ) -> ExactIrradiance {
        // Each bucket starts on a whole lane; zero sources pad it and add exactly nothing.
        let mut starts = Vec::with_capacity(sizes.len());
        let mut total = 0;
        for &n in &sizes {
            starts.push(total);
            total += n.next_multiple_of(LANES);
        }
        let mut packs = zero_packs(total / LANES);
        let mut cursor = starts.clone();
        // A run of sources is found and bucketed side by side, then placed in order: each
        // bucket fills from its start, so placing is serial, and the order is the sources'.
        let placed = (0..count).step_by(PLACE_RUN).flat_map(|first| {
            let run: Vec<Option<Placed>> = (first..(first + PLACE_RUN).min(count))
                .into_par_iter()
                .map(|i| source(i).and_then(|(v, l)| Some((bucket_of(i, v)?, v, l))))
                .collect();
            run.into_iter().flatten()
        });
        for (b, v, l) in placed {
            let at = cursor[b];
            cursor[b] += 1;
            let pack = &mut packs[at / LANES];
            for c in 0..3 {
                pack.vector[c][at % LANES] = v[c];
                pack.radiance[c][at % LANES] = l[c];
            }
        }
        drop((bucket_of, cursor));
        // The cones and moments of the buckets, side by side, in bucket order. The buckets held
        // are listed first, so that the collection knows its length and writes each bucket in
        // place: filtered, it gathered them in pieces and copied them, twice the memory.
        let held: Vec<usize> = (0..sizes.len()).filter(|&k| sizes[k] > 0).collect();
        let buckets: Vec<Bucket> = held.par_iter().map(|&k| bucket(&packs, starts[k], sizes[k])).collect();
        let groups = groups(&buckets, &sizes, &firsts);
        ExactIrradiance { packs, buckets, groups, clamped: Default::default() }
    }

    /// Σ L_i max(0, n·V_i) per channel: E, not E/π.
    pub(crate) fn sum(&self, n: Direction) -> Rgb<f64> {
        self.sum_block(&[n])[0]
    }

    /// [`ExactIrradiance::sum`] for each of `normals` (at most [`NORMAL_BLOCK`] of them), each
    /// summed in exactly the order it would be alone: a bucket is read once for all of them.
    pub(crate) fn sum_block(&self, normals: &[Direction]) -> Vec<Rgb<f64>> {
        let mut sums: Vec<Sum> = normals.iter().map(|n| Sum::new(n.vec().to_array())).collect();
        for group in &self.groups {
            let buckets = &self.buckets[group.buckets.clone()];
            for sum in &mut sums {
                match (buckets.len(), group.cone.side(sum.n)) {
                    (_, Side::Below) => {}
                    (_, Side::Above) => sum.add_moment(&group.cone.moment),
                    (1, Side::Across) => sum.add(self, buckets[0].start..buckets[0].end),
                    (_, Side::Across) => {
                        for bucket in buckets {
                            match bucket.side(sum.n) {
                                Side::Below => {}
                                Side::Above => sum.add_moment(&bucket.moment),
                                Side::Across => sum.add(self, bucket.start..bucket.end),
                            }
                        }
                    }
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
    /// n's components, one in every lane.
    spread: [f32x4; 3],
    lanes: [f32x4; 3],
    pending: usize,
    total: [f64; 3],
}

impl Sum {
    fn new(n: [f32; 3]) -> Sum {
        let spread = n.map(f32x4::splat);
        Sum { n, spread, lanes: [f32x4::ZERO; 3], pending: 0, total: [0.0; 3] }
    }

    /// Adds the sources in `range`, flushing the lanes every [`BLOCK`] sources.
    fn add(&mut self, exact: &ExactIrradiance, range: std::ops::Range<usize>) {
        let mut start = range.start;
        while start < range.end {
            let end = (start + BLOCK - self.pending).min(range.end);
            accumulate(&mut self.lanes, &exact.packs[start / LANES..end / LANES], self.spread);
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

/// Adds L_i max(0, n·V_i) for the sources in `packs` to `lanes`, `n` spread over the lanes.
/// Explicit vectors: left to itself, the compiler vectorised this loop well or badly as the
/// code around it changed.
fn accumulate(lanes: &mut [f32x4; 3], packs: &[Pack], [nx, ny, nz]: [f32x4; 3]) {
    let [mut ar, mut ag, mut ab] = *lanes;
    for Pack { vector: [x, y, z], radiance: [r, g, b] } in packs {
        // maxps gives 0 for a NaN product, as a select would.
        let t = (nx * f32x4::new(*x) + ny * f32x4::new(*y) + nz * f32x4::new(*z)).fast_max(f32x4::ZERO);
        ar += t * f32x4::new(*r);
        ag += t * f32x4::new(*g);
        ab += t * f32x4::new(*b);
    }
    *lanes = [ar, ag, ab];
}

/// Moves the lanes into the f64 total.
fn flush(lanes: &mut [f32x4; 3], total: &mut [f64; 3]) {
    for (t, lane) in total.iter_mut().zip(lanes.iter_mut()) {
        *t += lane.to_array().iter().map(|&v| v as f64).sum::<f64>();
        *lane = f32x4::ZERO;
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use relume_probe::{HdrImage, Mapping, Probe, Rotation};

    proptest! {
        /// Tiles cover every cell of any grid once, each tile a square of at most TILE × TILE
        /// cells listed in ascending order, and a group's four tiles are the 2 × 2 around
        /// the group's corner.
        #[test]
        fn latlong_tiles_cover_every_cell_once(columns in 1usize..70, rows in 1usize..40) {
            let tiles = LatLongTiles::new(columns, rows);
            let mut seen = vec![0u32; columns * rows];
            for k in 0..tiles.count() {
                let cells: Vec<usize> = tiles.cells(k).collect();
                prop_assert_eq!(cells.len(), tiles.size(k));
                prop_assert!(cells.windows(2).all(|w| w[0] < w[1]), "tile {} out of order", k);
                let (group, within) = (k / 4, k % 4);
                let corner = (
                    (group / columns.div_ceil(2 * TILE)) * 2 * TILE,
                    (group % columns.div_ceil(2 * TILE)) * 2 * TILE,
                );
                let origin = (corner.0 + (within / 2) * TILE, corner.1 + (within % 2) * TILE);
                for &i in &cells {
                    let (r, c) = (i / columns, i % columns);
                    prop_assert!((origin.0..origin.0 + TILE).contains(&r), "tile {}: row {}", k, r);
                    prop_assert!((origin.1..origin.1 + TILE).contains(&c), "tile {}: column {}", k, c);
                    seen[i] += 1;
                }
            }
            prop_assert!(seen.iter().all(|&n| n == 1));
        }
    }

    /// A constant lat-long whose grid of cells leaves the last tiles of each row and column
    /// partly filled (100 × 50 cells) still gives E = π L for every normal (closed form).
    #[test]
    fn partly_filled_tiles_keep_a_constant_probe_exact() {
        let l = [0.5f32, 1.0, 2.0];
        let probe = Probe::new(HdrImage::filled(200, 100, l), Mapping::LatLong, Rotation::IDENTITY).unwrap();
        let exact = ExactIrradiance::from_cells(&Cells::from_probe(&probe, 1).unwrap());
        for n in crate::metrics::fibonacci(64) {
            let e = exact.sum(n);
            for c in 0..3 {
                let want = std::f64::consts::PI * l[c] as f64;
                assert!((e[c] - want).abs() <= 1e-3 * want, "{n:?}: {e:?}");
            }
        }
    }
}
