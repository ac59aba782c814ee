//! A probe as a list of pixel sources: direction, exact solid angle, vector solid angle and
//! radiance per valid pixel, in world space. Every quadrature in this crate runs over it.

use relume_probe::mapping::latlong;
use relume_probe::par::prelude::*;
use relume_probe::{Geometry, HdrImage, Mapping, Probe};

use crate::hybrid::RowLight;
use crate::{Error, Rgb};

/// Valid pixels of a probe (or 2^K × 2^K blocks of them), structure-of-arrays so that the
/// exact sum vectorises.
#[derive(Clone, Debug, Default)]
pub struct PixelSource {
    /// Unit direction of each source (its solid-angle-weighted mean direction), world frame.
    pub direction: Vec<[f32; 3]>,
    /// Exact solid angle Ω_i.
    pub solid_angle: Vec<f32>,
    /// Vector solid angle V_i = ∫_pixel l dΩ: n·V_i is the pixel's exact ∫ n·l dΩ while the
    /// whole pixel lies above the horizon of n.
    pub vector: [Vec<f32>; 3],
    /// Radiance.
    pub radiance: Vec<Rgb<f32>>,
}

/// Gauss–Legendre 2×2 offsets from a pixel centre, in pixel units: ±1/(2√3).
const GAUSS_OFFSET: f32 = 0.288_675_13;

impl PixelSource {
    /// Number of sources.
    pub fn len(&self) -> usize {
        self.radiance.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.radiance.is_empty()
    }

    /// The probe's valid pixels, averaged over 2^`level` × 2^`level` blocks (weighted by solid
    /// angle, so total power is preserved).
    pub fn from_probe(probe: &Probe, level: u32) -> Result<PixelSource, Error> {
        Ok(Cells::from_probe(probe, level)?.source)
    }

    /// No sources, with room for `n`.
    pub(crate) fn with_capacity(n: usize) -> PixelSource {
        PixelSource {
            direction: Vec::with_capacity(n),
            solid_angle: Vec::with_capacity(n),
            vector: [(); 3].map(|_| Vec::with_capacity(n)),
            radiance: Vec::with_capacity(n),
        }
    }

    /// Appends `other`'s sources.
    pub fn extend(&mut self, other: PixelSource) {
        self.direction.extend(other.direction);
        self.solid_angle.extend(other.solid_angle);
        for c in 0..3 {
            self.vector[c].extend_from_slice(&other.vector[c]);
        }
        self.radiance.extend(other.radiance);
    }

    /// One source per `block × block` block of valid pixels: their summed vector solid angle and
    /// solid angle, and their power over that solid angle; with each source's block index,
    /// row-major in the grid of blocks.
    fn blocks(
        g: &Geometry,
        image: &HdrImage,
        tables: &PixelTables,
        rotation: glam::Mat3,
        block: usize,
    ) -> (PixelSource, Vec<u32>, Vec<RowLight>) {
        if let PixelTables::LatLong(t) = tables {
            return PixelSource::latlong_blocks(t, image, rotation, block);
        }
        let columns = g.width().div_ceil(block);
        // One row of blocks at a time, read pixel row by pixel row: each block still sums its
        // pixels in row order, as `BlockSum::of` does.
        let rows: Vec<(PixelSource, Vec<u32>, Vec<RowLight>)> = (0..g.height().div_ceil(block))
            .into_par_iter()
            .map(|by| {
                let (sums, light) = row_of_blocks(g, image, tables, block, by);
                let mut out = PixelSource::with_capacity(sums.len());
                let mut index = Vec::with_capacity(sums.len());
                for (bx, sum) in sums.iter().enumerate() {
                    if sum.omega <= 0.0 {
                        continue;
                    }
                    let Cell { direction, solid_angle, vector, radiance } = sum.cell(rotation);
                    out.direction.push(direction);
                    out.solid_angle.push(solid_angle);
                    for c in 0..3 {
                        out.vector[c].push(vector[c]);
                    }
                    out.radiance.push(radiance);
                    index.push((by * columns + bx) as u32);
                }
                (out, index, light)
            })
            .collect();
        let count = rows.iter().map(|(r, _, _)| r.len()).sum();
        let mut all = PixelSource::with_capacity(count);
        let mut index = Vec::with_capacity(count);
        let mut light = Vec::with_capacity(g.height());
        for (r, i, l) in rows {
            all.extend(r);
            index.extend(i);
            light.extend(l);
        }
        (all, index, light)
    }

    /// [`PixelSource::blocks`] of a lat-long, each of whose blocks holds pixels of positive
    /// solid angle, so that every block is a cell and each row of blocks writes its cells in
    /// place. Gathering rows and then copying them took as long as reading the pixels (1.0
    /// against 0.9 ms for a 512 × 256 probe at two threads), and the copy was serial.
    fn latlong_blocks(
        t: &LatLongTables,
        image: &HdrImage,
        rotation: glam::Mat3,
        block: usize,
    ) -> (PixelSource, Vec<u32>, Vec<RowLight>) {
        let (w, h) = (image.width(), image.height());
        let columns = w.div_ceil(block);
        let n = columns * h.div_ceil(block);
        let mut all = PixelSource {
            direction: vec![[0.0; 3]; n],
            solid_angle: vec![0.0; n],
            vector: [(); 3].map(|_| vec![0.0; n]),
            radiance: vec![[0.0; 3]; n],
        };
        let mut light = vec![RowLight::default(); h];
        let column_sums = t.column_sums(block);
        let PixelSource { direction, solid_angle, vector: [x, y, z], radiance } = &mut all;
        let rows: Vec<CellRow> = direction
            .chunks_mut(columns)
            .zip(solid_angle.chunks_mut(columns))
            .zip(x.chunks_mut(columns).zip(y.chunks_mut(columns)).zip(z.chunks_mut(columns)))
            .zip(radiance.chunks_mut(columns))
            .map(|(((direction, solid_angle), ((x, y), z)), radiance)| CellRow {
                direction,
                solid_angle,
                vector: [x, y, z],
                radiance,
            })
            .collect();
        rows.into_par_iter().zip(light.par_chunks_mut(block)).enumerate().for_each(
            |(by, (mut row, lights))| {
                let (sums, row_lights) = latlong_row_of_blocks(t, image, block, by, &column_sums);
                lights.copy_from_slice(&row_lights);
                for (bx, sum) in sums.iter().enumerate() {
                    row.set(bx, sum.cell(rotation));
                }
            },
        );
        (all, (0..n as u32).collect(), light)
    }
}

/// One cell as it is stored: the block's sums in the world frame, its radiance their mean.
struct Cell {
    direction: [f32; 3],
    solid_angle: f32,
    vector: [f32; 3],
    radiance: Rgb<f32>,
}

/// One row of blocks' part of every array of a lat-long's cells.
struct CellRow<'a> {
    direction: &'a mut [[f32; 3]],
    solid_angle: &'a mut [f32],
    vector: [&'a mut [f32]; 3],
    radiance: &'a mut [Rgb<f32>],
}

impl CellRow<'_> {
    fn set(&mut self, k: usize, cell: Cell) {
        self.direction[k] = cell.direction;
        self.solid_angle[k] = cell.solid_angle;
        for c in 0..3 {
            self.vector[c][k] = cell.vector[c];
        }
        self.radiance[k] = cell.radiance;
    }
}

/// The sums of every block in the row of blocks `by`, from `pixel`'s vector solid angles and
/// solid angles, and each pixel row's light.
fn row_of_blocks(
    g: &Geometry,
    image: &HdrImage,
    tables: &PixelTables,
    block: usize,
    by: usize,
) -> (Vec<BlockSum>, Vec<RowLight>) {
    let w = g.width();
    let mut sums: Vec<BlockSum> = (0..w.div_ceil(block)).map(|_| BlockSum::default()).collect();
    let mut lights = Vec::with_capacity(block);
    for y in by * block..((by + 1) * block).min(g.height()) {
        let row = &image.pixels()[y * w..(y + 1) * w];
        // The row's light for the split, while the row is in cache.
        let mut light = RowLight::default();
        for (x, (l, pixel)) in row.iter().zip(tables.row(g, y)).enumerate() {
            let Some((pv, po)) = pixel else { continue };
            light.add(*l, po);
            // Blocks are powers of two: a shift, where a division took a quarter of the time.
            let sum = &mut sums[x >> block.trailing_zeros()];
            for c in 0..3 {
                sum.v[c] += pv[c];
                sum.power[c] += l[c] as f64 * po;
            }
            sum.omega += po;
        }
        lights.push(light);
    }
    (sums, lights)
}

/// [`row_of_blocks`] for a lat-long, whose pixels are all valid and whose rows each share one
/// solid angle: each block's run of a row is summed and then weighted once, and its vector
/// solid angle, separable into row and column factors, is the product of their sums. Per
/// pixel, three additions are left of what was a dozen operations.
fn latlong_row_of_blocks(
    t: &LatLongTables,
    image: &HdrImage,
    block: usize,
    by: usize,
    column_sums: &[[f64; 3]],
) -> (Vec<BlockSum>, Vec<RowLight>) {
    let (w, h) = (image.width(), image.height());
    let rows = by * block..((by + 1) * block).min(h);
    let row_sum = factor_sum(&t.rows[rows.clone()]);
    let mut sums: Vec<BlockSum> = column_sums
        .iter()
        .map(|&columns| BlockSum { v: block_vector(row_sum, columns), ..Default::default() })
        .collect();
    let mut lights = Vec::with_capacity(block);
    for y in rows {
        let row = &image.pixels()[y * w..(y + 1) * w];
        let omega = t.rows[y][2];
        lights.push(RowLight::latlong(row, omega));
        for (sum, run) in sums.iter_mut().zip(row.chunks(block)) {
            sum.add_latlong_run(run.iter().copied(), omega);
        }
    }
    (sums, lights)
}

/// One block's summed vector solid angle, solid angle and power, over its valid pixels.
#[derive(Default)]
struct BlockSum {
    v: [f64; 3],
    omega: f64,
    power: [f64; 3],
}

impl BlockSum {
    /// The cell of a block of positive solid angle, its vector turned into the world frame.
    fn cell(&self, rotation: glam::Mat3) -> Cell {
        let v = self.v;
        let vw = rotation * glam::Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
        Cell {
            direction: vw.normalize_or_zero().to_array(),
            solid_angle: self.omega as f32,
            vector: vw.to_array(),
            radiance: self.power.map(|p| (p / self.omega) as f32),
        }
    }

    /// Adds a run of one lat-long row's pixels, each of solid angle `omega`: their radiance
    /// summed in order, then weighted.
    fn add_latlong_run(&mut self, run: impl Iterator<Item = Rgb<f32>>, omega: f64) {
        let (mut radiance, mut n) = ([0.0f64; 3], 0usize);
        for l in run {
            for c in 0..3 {
                radiance[c] += l[c] as f64;
            }
            n += 1;
        }
        for c in 0..3 {
            self.power[c] += radiance[c] * omega;
        }
        self.omega += omega * n as f64;
    }

    /// The sums of the `block × block` block at (`bx`, `by`), in row order, of the radiance
    /// `value` gives each pixel.
    fn of(
        g: &Geometry,
        value: &impl Fn(usize, usize) -> Rgb<f32>,
        tables: &PixelTables,
        block: usize,
        (bx, by): (usize, usize),
    ) -> BlockSum {
        let (w, h) = (g.width(), g.height());
        let (rows, columns) = (by * block..((by + 1) * block).min(h), bx * block..((bx + 1) * block).min(w));
        // As `latlong_row_of_blocks` sums it, to the bit.
        if let PixelTables::LatLong(t) = tables {
            let v = block_vector(factor_sum(&t.rows[rows.clone()]), factor_sum(&t.cols[columns.clone()]));
            let mut sum = BlockSum { v, ..Default::default() };
            for y in rows {
                sum.add_latlong_run(columns.clone().map(|x| value(x, y)), t.rows[y][2]);
            }
            return sum;
        }
        let mut sum = BlockSum::default();
        for y in rows {
            for x in columns.clone() {
                if !g.is_valid(x, y) {
                    continue;
                }
                let (pv, po) = tables.pixel(g, x, y);
                let l = value(x, y);
                for c in 0..3 {
                    sum.v[c] += pv[c];
                    sum.power[c] += l[c] as f64 * po;
                }
                sum.omega += po;
            }
        }
        sum
    }
}

/// A probe averaged into 2^`level` × 2^`level` blocks that know their place in the grid of
/// blocks, so that a coarser level is a sum of this one: `auto` reads the probe's pixels once
/// and derives every level it tries from that.
#[derive(Clone, Debug)]
pub struct Cells {
    level: u32,
    /// Blocks per row and rows of blocks.
    grid: (usize, usize),
    /// Each source's block, row-major.
    index: Vec<u32>,
    source: PixelSource,
    /// Each pixel row's light, measured as the cells were read: what the split searches.
    light: Vec<RowLight>,
    /// Whether the probe is a lat-long, whose grid of blocks is laid out by direction.
    latlong: bool,
}

/// The coarsest level: blocks of 4096 × 4096 pixels, more than any probe's side.
pub const MAX_LEVEL: u32 = 12;

impl Cells {
    /// The probe's valid pixels averaged over 2^`level` × 2^`level` blocks (weighted by solid
    /// angle, so total power is preserved).
    pub fn from_probe(probe: &Probe, level: u32) -> Result<Cells, Error> {
        if level > MAX_LEVEL {
            return Err(Error::parameter("level", format!("level {level} is more than {MAX_LEVEL}")));
        }
        let g = *probe.geometry();
        let block = 1usize << level;
        check_face(&g, level)?;
        let rotation = probe.world_from_probe().matrix();
        // Lat-long pixels have closed-form vector solid angles, separable into row and column
        // factors; tabulating them keeps trigonometry out of the per-pixel loop.
        let tables = PixelTables::new(&g);
        let (source, index, light) = if level == 0 {
            PixelSource::pixels(&g, probe.image(), &tables, rotation)
        } else {
            PixelSource::blocks(&g, probe.image(), &tables, rotation, block)
        };
        let grid = (g.width().div_ceil(block), g.height().div_ceil(block));
        Ok(Cells { level, grid, index, source, light, latlong: g.mapping() == Mapping::LatLong })
    }

    /// The cells of `probe`, the probe these cells were made from, after `changes` (pixel
    /// index and new radiance, as the split leaves its remainder): the blocks that hold a
    /// changed pixel are summed again, the rest are kept. Equal, bit for bit, to
    /// [`Cells::from_probe`] of the changed probe, without making it.
    pub fn with_changes(&self, probe: &Probe, changes: &[(usize, Rgb<f32>)]) -> Result<Cells, Error> {
        Ok(self.replaced(&self.changed(probe, changes)?))
    }

    /// A copy with the radiance of cells replaced: `changed` as (cell, radiance), as
    /// [`Cells::changed`] gives them.
    pub fn replaced(&self, changed: &[(usize, Rgb<f32>)]) -> Cells {
        let mut cells = self.clone();
        for &(k, l) in changed {
            cells.source.radiance[k] = l;
        }
        cells
    }

    /// The cells that `changes` (pixel index, new radiance) alter, as (cell, new radiance), in
    /// ascending cell order: what [`Cells::with_changes`] writes, without a copy of every cell.
    pub fn changed(
        &self,
        probe: &Probe,
        changes: &[(usize, Rgb<f32>)],
    ) -> Result<Vec<(usize, Rgb<f32>)>, Error> {
        let g = *probe.geometry();
        let w = g.width();
        let at = |block: usize| self.index.binary_search(&(block as u32)).ok();
        if self.level == 0 {
            // One cell per valid pixel, holding its radiance as it is; the last change to a
            // pixel holds, as it would written in turn.
            let mut out: Vec<(usize, Rgb<f32>)> =
                changes.iter().filter_map(|&(i, l)| Some((at(i)?, l))).collect();
            out.reverse();
            out.sort_by_key(|&(k, _)| k);
            out.dedup_by_key(|&mut (k, _)| k);
            return Ok(out);
        }
        // Each change's key: its block, then its place in the block, row by row (under 2^24
        // for a level of at most 12), which orders a block's pixels as their indices do.
        let (level, mask) = (self.level, (1usize << self.level) - 1);
        let within = |x: usize, y: usize| ((y & mask) << level | (x & mask)) as u64;
        let key = |i: usize| {
            let (x, y) = (i % w, i / w);
            let block = (y >> level) * self.grid.0 + (x >> level);
            (block as u64) << 24 | within(x, y)
        };
        // Sorted by key and place in `changes`, so that each block's changes lie together and
        // the last change to a pixel comes last: it holds, as it would written in turn. No two
        // are equal, so an unstable sort, which needs no buffer, gives the stable order.
        let mut sorted: Vec<(u64, usize)> =
            changes.iter().enumerate().map(|(at, &(i, _))| (key(i), at)).collect();
        sorted.sort_unstable();
        let tables = PixelTables::for_few(&g);
        let mut out = Vec::new();
        for run in sorted.chunk_by(|a, b| a.0 >> 24 == b.0 >> 24) {
            let block = (run[0].0 >> 24) as usize;
            let Some(k) = at(block) else { continue };
            let value = |x: usize, y: usize| {
                let key = (block as u64) << 24 | within(x, y);
                match run.partition_point(|c| c.0 <= key) {
                    j if j > 0 && run[j - 1].0 == key => changes[run[j - 1].1].1,
                    _ => probe.image().get(x, y),
                }
            };
            let corner = (block % self.grid.0, block / self.grid.0);
            let BlockSum { omega, power, .. } = BlockSum::of(&g, &value, &tables, 1 << self.level, corner);
            out.push((k, power.map(|p| (p / omega) as f32)));
        }
        Ok(out)
    }

    /// The level: blocks of 2^level pixels a side.
    pub fn level(&self) -> u32 {
        self.level
    }

    /// Each pixel row's light in the probe these cells were read from, as
    /// [`crate::split_lit`] takes it: the split then reads only the rows that can hold a source.
    pub fn light(&self) -> &[RowLight] {
        &self.light
    }

    /// A lat-long's grid of blocks, as (columns, rows); `None` for other mappings.
    pub fn latlong_grid(&self) -> Option<(usize, usize)> {
        self.latlong.then_some(self.grid)
    }

    /// The sources.
    pub fn source(&self) -> &PixelSource {
        &self.source
    }

    /// The sources, without their places.
    pub fn into_source(self) -> PixelSource {
        self.source
    }

    /// The same probe at the coarser `level`: each block the sum of the 2^(level − self.level)
    /// blocks a side it covers, as [`Cells::from_probe`] would make it up to rounding.
    pub fn coarsen(&self, level: u32, probe_geometry: &Geometry) -> Result<Cells, Error> {
        self.coarsen_changed(&[], level, probe_geometry)
    }

    /// [`Cells::coarsen`] of these cells after `changed` (cell, radiance), in ascending cell
    /// order as [`Cells::changed`] gives them: the same, bit for bit, as coarsening
    /// [`Cells::replaced`], without a copy of every cell.
    pub fn coarsen_changed(
        &self,
        changed: &[(usize, Rgb<f32>)],
        level: u32,
        probe_geometry: &Geometry,
    ) -> Result<Cells, Error> {
        if level < self.level || level > MAX_LEVEL {
            return Err(Error::parameter(
                "level",
                format!("cannot coarsen level {} to level {level}", self.level),
            ));
        }
        check_face(probe_geometry, level)?;
        let shift = level - self.level;
        let (columns, rows) = (self.grid.0.div_ceil(1 << shift), self.grid.1.div_ceil(1 << shift));
        // Vector solid angle, solid angle and power per coarse block, summed in f64. The cells
        // are in ascending block order, so each row of coarse blocks sums its own run of them,
        // in cell order, side by side with the others.
        let mut sums = vec![[0.0f64; 7]; columns * rows];
        let coarse_row = |i: u32| (i as usize / self.grid.0) >> shift;
        sums.par_chunks_mut(columns).enumerate().for_each(|(row, sums)| {
            let first = self.index.partition_point(|&i| coarse_row(i) < row);
            let end = first + self.index[first..].partition_point(|&i| coarse_row(i) == row);
            let mut changes = changed[changed.partition_point(|&(j, _)| j < first)..].iter().peekable();
            for (k, &i) in self.index.iter().enumerate().take(end).skip(first) {
                let sum = &mut sums[(i as usize % self.grid.0) >> shift];
                let omega = self.source.solid_angle[k] as f64;
                // The last change to a cell holds, as it would written in turn.
                let mut radiance = self.source.radiance[k];
                while let Some(&&(j, l)) = changes.peek().filter(|&&&(j, _)| j <= k) {
                    changes.next();
                    if j == k {
                        radiance = l;
                    }
                }
                for c in 0..3 {
                    sum[c] += self.source.vector[c][k] as f64;
                    sum[3 + c] += radiance[c] as f64 * omega;
                }
                sum[6] += omega;
            }
        });
        let mut source = PixelSource::default();
        let mut index = Vec::new();
        for (i, sum) in sums.iter().enumerate().filter(|(_, s)| s[6] > 0.0) {
            let v = glam::Vec3::new(sum[0] as f32, sum[1] as f32, sum[2] as f32);
            source.direction.push(v.normalize_or_zero().to_array());
            source.solid_angle.push(sum[6] as f32);
            for c in 0..3 {
                source.vector[c].push(v[c]);
            }
            source.radiance.push([3, 4, 5].map(|c| (sum[c] / sum[6]) as f32));
            index.push(i as u32);
        }
        Ok(Cells {
            level,
            grid: (columns, rows),
            index,
            source,
            light: self.light.clone(),
            latlong: self.latlong,
        })
    }
}

/// Refuses a level whose blocks would straddle two faces of a cube map.
fn check_face(g: &Geometry, level: u32) -> Result<(), Error> {
    let block = 1usize << level;
    match g.face_size().filter(|face| block > 1 && face % block != 0) {
        Some(face) => Err(Error::parameter(
            "level",
            format!("level {level}: the cube face size {face} is not a multiple of {block}"),
        )),
        None => Ok(()),
    }
}

/// Each pixel's world-space vector solid angle and radiance, computed when asked: what exact
/// quadrature over every pixel reads, without holding a list of them.
pub(crate) struct PixelIntegrals<'a> {
    geometry: Geometry,
    image: &'a HdrImage,
    tables: PixelTables,
    rotation: Option<glam::Mat3>,
}

impl<'a> PixelIntegrals<'a> {
    pub(crate) fn new(probe: &'a Probe) -> PixelIntegrals<'a> {
        let g = *probe.geometry();
        let rotation = probe.world_from_probe().matrix();
        PixelIntegrals {
            tables: PixelTables::new(&g),
            geometry: g,
            image: probe.image(),
            rotation: (rotation != glam::Mat3::IDENTITY).then_some(rotation),
        }
    }

    /// Pixels, row-major, valid or not.
    pub(crate) fn len(&self) -> usize {
        self.geometry.len()
    }

    /// Pixel `i`'s vector solid angle and radiance, or `None` where it is not part of the
    /// sphere: the same values, in the same order, as level 0 of [`PixelSource::from_probe`].
    pub(crate) fn get(&self, i: usize) -> Option<([f32; 3], Rgb<f32>)> {
        let w = self.geometry.width();
        let (x, y) = (i % w, i / w);
        if !self.geometry.is_valid(x, y) {
            return None;
        }
        let (v, omega) = self.tables.pixel(&self.geometry, x, y);
        if (omega as f32) <= 0.0 {
            return None;
        }
        let mut v = glam::Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
        if let Some(r) = self.rotation {
            v = r * v;
        }
        Some((v.to_array(), self.image.pixels()[i]))
    }
}

/// What makes pixels' integrals cheap: lat-long ones are separable into row and column factors,
/// a cube map's are the same on every face, so a table of one face serves all six, and a
/// radial map's are mirror images across its two axes, so a table of one quadrant serves four.
pub(crate) enum PixelTables {
    LatLong(LatLongTables),
    Cube(CubeTables),
    /// Mirror balls and angular maps: one quadrant's pixels by quadrature.
    Radial(RadialTables),
}

impl PixelTables {
    pub(crate) fn new(g: &Geometry) -> PixelTables {
        PixelTables::new_unless_radial(g).unwrap_or_else(|| PixelTables::Radial(RadialTables::new(g, true)))
    }

    /// The same integrals for a few pixels: a radial map's are not tabulated.
    pub(crate) fn for_few(g: &Geometry) -> PixelTables {
        match PixelTables::new_unless_radial(g) {
            Some(tables) => tables,
            None => PixelTables::Radial(RadialTables::new(g, false)),
        }
    }

    fn new_unless_radial(g: &Geometry) -> Option<PixelTables> {
        match (g.mapping(), g.face_size()) {
            (Mapping::LatLong, _) => Some(PixelTables::LatLong(LatLongTables::new(g.width(), g.height()))),
            (_, Some(_)) => Some(PixelTables::Cube(CubeTables::new(g))),
            _ => None,
        }
    }

    /// Row `y`'s pixels' vector solid angles and exact solid angles, `None` where the mapping
    /// has no pixel. A cube's face is found once a face's width: found for each pixel, twice
    /// over with the validity check, it was most of reading a cube's cells.
    pub(crate) fn row(&self, g: &Geometry, y: usize) -> Vec<Option<([f64; 3], f64)>> {
        let w = g.width();
        let PixelTables::Cube(t) = self else {
            return (0..w).map(|x| g.is_valid(x, y).then(|| self.pixel(g, x, y))).collect();
        };
        let n = t.size;
        let mut out = Vec::with_capacity(w);
        for x0 in (0..w).step_by(n) {
            let face = g.face_pixel(x0, y);
            out.extend((x0..(x0 + n).min(w)).map(|x| face.as_ref().map(|f| t.in_face(f, x - x0, y % n))));
        }
        out
    }

    /// Pixel `(x, y)`'s vector solid angle and exact solid angle.
    pub(crate) fn pixel(&self, g: &Geometry, x: usize, y: usize) -> ([f64; 3], f64) {
        match self {
            PixelTables::LatLong(t) => t.pixel(x, y),
            PixelTables::Cube(t) => t.pixel(g, x, y),
            PixelTables::Radial(t) => t.pixel(x, y),
        }
    }
}

/// A radial map's top-left quadrant of pixels (with the middle row and column of an odd size):
/// each pixel's vector solid angle and solid angle. The map is symmetric about its vertical axis
/// (x → −x) and its horizontal one (y → −y), and so are its pixels' integrals.
pub(crate) struct RadialTables {
    geometry: Geometry,
    half: (usize, usize),
    /// The quadrant, row-major; `None` where only a few pixels are asked for, each of which
    /// is then integrated from its mirror image in the quadrant, as the table would give it.
    local: Option<Vec<([f64; 3], f64)>>,
}

impl RadialTables {
    fn new(g: &Geometry, tabulate: bool) -> RadialTables {
        let half = (g.width().div_ceil(2), g.height().div_ceil(2));
        let local = tabulate.then(|| {
            (0..half.0 * half.1).into_par_iter().map(|k| gauss_vector(g, k % half.0, k / half.0)).collect()
        });
        RadialTables { geometry: *g, half, local }
    }

    fn pixel(&self, x: usize, y: usize) -> ([f64; 3], f64) {
        let (mx, my) = (self.geometry.width() - 1 - x, self.geometry.height() - 1 - y);
        let (qx, qy) = (x.min(mx), y.min(my));
        let ([vx, vy, vz], omega) = match &self.local {
            Some(local) => local[qy * self.half.0 + qx],
            None => gauss_vector(&self.geometry, qx, qy),
        };
        // Right of the axis x points the other way; below it, y does.
        let vx = if x > mx { -vx } else { vx };
        let vy = if y > my { -vy } else { vy };
        ([vx, vy, vz], omega)
    }
}

/// One cube face's pixels' vector solid angles in the face's frame (along S, T and the axis)
/// and their solid angles, row-major: measured on the first face that holds each position.
pub(crate) struct CubeTables {
    size: usize,
    local: Vec<[f64; 4]>,
}

impl CubeTables {
    fn new(g: &Geometry) -> CubeTables {
        let size = g.face_size().unwrap_or(1);
        // The first face's corner pixel: its tile is the size × size block from there.
        let corner = (0..g.len())
            .map(|i| (i % g.width(), i / g.width()))
            .find(|&(x, y)| g.face_pixel(x, y).is_some_and(|f| f.column == 0 && f.row == 0));
        let Some((x0, y0)) = corner else { return CubeTables { size, local: vec![[0.0; 4]; size * size] } };
        // A face is symmetric under the square's eight symmetries, and so are its pixels'
        // integrals: one eighth, the quadrant's pixels on and below its diagonal, serves all.
        // The whole face took 45 ms at 512², three times in a prefilter.
        let half = size.div_ceil(2);
        let eighth: Vec<[f64; 4]> = (0..half * half)
            .into_par_iter()
            .map(|k| {
                let (column, row) = (k % half, k / half);
                let Some(f) = g.face_pixel(x0 + column, y0 + row).filter(|_| column <= row) else {
                    return [0.0; 4];
                };
                let (v, omega) = gauss_vector(g, x0 + column, y0 + row);
                let v = glam::DVec3::from(v);
                [v.dot(f.s.as_dvec3()), v.dot(f.t.as_dvec3()), v.dot(f.axis.as_dvec3()), omega]
            })
            .collect();
        // Across the diagonal S and T trade places; across the middle one of them turns.
        let quadrant = |column: usize, row: usize| match column <= row {
            true => eighth[row * half + column],
            false => {
                let [s, t, a, omega] = eighth[column * half + row];
                [t, s, a, omega]
            }
        };
        let local = (0..size * size)
            .map(|k| {
                let (column, row) = (k % size, k / size);
                let (across, down) = (size - 1 - column, size - 1 - row);
                let [s, t, a, omega] = quadrant(column.min(across), row.min(down));
                [if column > across { -s } else { s }, if row > down { -t } else { t }, a, omega]
            })
            .collect();
        CubeTables { size, local }
    }

    fn pixel(&self, g: &Geometry, x: usize, y: usize) -> ([f64; 3], f64) {
        let Some(f) = g.face_pixel(x, y) else { return ([0.0; 3], 0.0) };
        self.in_face(&f, f.column, f.row)
    }

    /// The integrals of the pixel at `column` and `row` of `face`'s face.
    fn in_face(&self, face: &relume_probe::FacePixel, column: usize, row: usize) -> ([f64; 3], f64) {
        let [s, t, a, omega] = self.local[row * self.size + column];
        let v = face.s.as_dvec3() * s + face.t.as_dvec3() * t + face.axis.as_dvec3() * a;
        (v.to_array(), omega)
    }
}

impl PixelSource {
    /// Level 0: one source per valid pixel, written row by row into preallocated arrays; with
    /// each source's pixel index.
    fn pixels(
        g: &Geometry,
        image: &HdrImage,
        tables: &PixelTables,
        rotation: glam::Mat3,
    ) -> (PixelSource, Vec<u32>, Vec<RowLight>) {
        let (w, h) = (g.width(), g.height());
        let n = w * h;
        let mut direction = vec![[0.0f32; 3]; n];
        let mut solid_angle = vec![0.0f32; n];
        let mut vector = vec![[0.0f32; 3]; n];
        let identity = rotation == glam::Mat3::IDENTITY;
        direction
            .par_chunks_mut(w)
            .zip(solid_angle.par_chunks_mut(w))
            .zip(vector.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, ((dir_row, omega_row), v_row))| {
                for (x, pixel) in tables.row(g, y).into_iter().enumerate() {
                    let Some((v, omega)) = pixel else { continue };
                    let mut v = glam::Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
                    if !identity {
                        v = rotation * v;
                    }
                    dir_row[x] = v.normalize_or_zero().to_array();
                    omega_row[x] = omega as f32;
                    v_row[x] = v.to_array();
                }
            });
        let keep: Vec<usize> = (0..n).filter(|&i| solid_angle[i] > 0.0).collect();
        let pick = |i: &usize| vector[*i];
        let source = PixelSource {
            direction: keep.iter().map(|&i| direction[i]).collect(),
            solid_angle: keep.iter().map(|&i| solid_angle[i]).collect(),
            vector: [0, 1, 2].map(|c| keep.iter().map(|i| pick(i)[c]).collect()),
            radiance: keep.iter().map(|&i| image.pixels()[i]).collect(),
        };
        (source, keep.iter().map(|&i| i as u32).collect(), row_lights(g, image, tables))
    }
}

/// Each pixel row's light, as [`row_of_blocks`] and [`latlong_row_of_blocks`] measure it while
/// they read the blocks.
pub(crate) fn row_lights(g: &Geometry, image: &HdrImage, tables: &PixelTables) -> Vec<RowLight> {
    let w = g.width();
    (0..g.height())
        .into_par_iter()
        .map(|y| {
            let row = &image.pixels()[y * w..(y + 1) * w];
            if let PixelTables::LatLong(t) = tables {
                return RowLight::latlong(row, t.rows[y][2]);
            }
            let mut light = RowLight::default();
            for (l, pixel) in row.iter().zip(tables.row(g, y)) {
                if let Some((_, omega)) = pixel {
                    light.add(*l, omega);
                }
            }
            light
        })
        .collect()
}

/// Row and column factors of the lat-long pixels' exact vector solid angles: the integral of
/// (sin φ sin θ, cos θ, −cos φ sin θ) sin θ dθ dφ over a pixel is
/// (A·(cos φ₀ − cos φ₁), B·(φ₁ − φ₀), −A·(sin φ₁ − sin φ₀)) with A = ∫ sin²θ dθ and
/// B = ∫ sin θ cos θ dθ over the row. Solid angles are the probe crate's.
pub(crate) struct LatLongTables {
    /// Per row: A, B, the row's pixel solid angle.
    rows: Vec<[f64; 3]>,
    /// Per column: cos φ₀ − cos φ₁, φ₁ − φ₀, sin φ₁ − sin φ₀.
    cols: Vec<[f64; 3]>,
}

impl LatLongTables {
    pub(crate) fn new(w: usize, h: usize) -> LatLongTables {
        use std::f64::consts::PI;
        let sin2 = |t: f64| 0.5 * (t - t.sin() * t.cos());
        let rows = (0..h)
            .map(|y| {
                let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
                let omega = latlong::row_solid_angle(y, w, h);
                [sin2(t1) - sin2(t0), 0.5 * (t1.sin().powi(2) - t0.sin().powi(2)), omega]
            })
            .collect();
        let cols = (0..w)
            .map(|x| {
                let (p0, p1) = (2.0 * PI * x as f64 / w as f64, 2.0 * PI * (x + 1) as f64 / w as f64);
                [p0.cos() - p1.cos(), p1 - p0, p1.sin() - p0.sin()]
            })
            .collect();
        LatLongTables { rows, cols }
    }

    pub(crate) fn pixel(&self, x: usize, y: usize) -> ([f64; 3], f64) {
        // One pixel is a block of one row and one column.
        (block_vector(self.rows[y], self.cols[x]), self.rows[y][2])
    }

    /// The column factors summed over each run of `block` columns.
    fn column_sums(&self, block: usize) -> Vec<[f64; 3]> {
        self.cols.chunks(block).map(factor_sum).collect()
    }
}

/// Row or column factors summed, in order.
fn factor_sum(factors: &[[f64; 3]]) -> [f64; 3] {
    factors.iter().fold([0.0f64; 3], |s, f| [s[0] + f[0], s[1] + f[1], s[2] + f[2]])
}

/// The summed vector solid angle of a block of lat-long pixels from its row factors' sum and its
/// column factors' sum: each component of a pixel's is a row factor times a column factor, so
/// the block's is the product of their sums.
fn block_vector([a, b, _]: [f64; 3], [c, dphi, s]: [f64; 3]) -> [f64; 3] {
    [a * c, b * dphi, -a * s]
}

/// Vector solid angle by 2×2 Gauss–Legendre over the pixel, with its exact solid angle.
fn gauss_vector(g: &relume_probe::Geometry, x: usize, y: usize) -> ([f64; 3], f64) {
    let mut v = [0.0f64; 3];
    for (dx, dy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let (px, py) = (x as f32 + 0.5 + dx * GAUSS_OFFSET, y as f32 + 0.5 + dy * GAUSS_OFFSET);
        if let Some((d, density)) = g.direction_and_density(px, py) {
            for c in 0..3 {
                v[c] += 0.25 * (d.vec()[c] * density) as f64;
            }
        }
    }
    (v, g.solid_angle(x, y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use relume_probe::Rotation;

    /// Every face of every cube layout holds the same patch of its face at each pixel position,
    /// so one face's table, itself one eighth of the face mirrored, gives each pixel's own
    /// quadrature, for odd faces (with a middle row and column) and even.
    #[test]
    fn one_face_table_gives_every_cube_pixel_its_own_integrals() {
        let layouts = [
            (Mapping::CubeStrip, 8, 48),
            (Mapping::CubeStrip, 7, 42),
            (Mapping::CubeCrossH, 28, 21),
            (Mapping::CubeCrossH, 32, 24),
            (Mapping::CubeCrossV, 24, 32),
            (Mapping::CubeRow, 48, 8),
        ];
        for (mapping, w, h) in layouts {
            let g = Geometry::new(mapping, w, h).unwrap();
            let tables = PixelTables::new(&g);
            assert!(matches!(tables, PixelTables::Cube(_)));
            // A row, read a face at a time, is its pixels one by one, to the bit.
            for y in 0..h {
                let one_by_one: Vec<_> =
                    (0..w).map(|x| g.is_valid(x, y).then(|| tables.pixel(&g, x, y))).collect();
                assert_eq!(tables.row(&g, y), one_by_one, "{mapping:?} row {y}");
            }
            for (x, y) in (0..h).flat_map(|y| (0..w).map(move |x| (x, y))) {
                let (v, omega) = tables.pixel(&g, x, y);
                let (expected_v, _) = gauss_vector(&g, x, y);
                assert!((omega - g.solid_angle(x, y)).abs() < 1e-12, "{mapping:?} ({x}, {y})");
                assert!(
                    (0..3).all(|c| (v[c] - expected_v[c]).abs() < 1e-7),
                    "{mapping:?} ({x}, {y}): {v:?} {expected_v:?}"
                );
            }
        }
    }

    /// A quadrant's table gives every pixel of a radial map its own integrals, odd sizes (with
    /// a middle row and column) and even, from the table and without it.
    #[test]
    fn one_quadrant_gives_every_radial_pixel_its_own_integrals() {
        for (mapping, w, h) in
            [(Mapping::MirrorBall, 33, 33), (Mapping::MirrorBall, 40, 40), (Mapping::Angular, 31, 31)]
        {
            let g = Geometry::new(mapping, w, h).unwrap();
            for tables in [PixelTables::new(&g), PixelTables::for_few(&g)] {
                assert!(matches!(tables, PixelTables::Radial(_)));
                for (x, y) in (0..h).flat_map(|y| (0..w).map(move |x| (x, y))) {
                    let (v, omega) = tables.pixel(&g, x, y);
                    let (expected_v, expected_omega) = gauss_vector(&g, x, y);
                    // f32 rounding of the quadrature points, relative to a whole pixel's solid
                    // angle: at the rim, where directions turn fastest, it reaches 1.4e-6.
                    let tolerance = 1e-5 * 4.0 * std::f64::consts::PI / (w * h) as f64;
                    assert!(
                        (omega - expected_omega).abs() <= tolerance,
                        "{mapping:?} ({x}, {y}): {omega} {expected_omega}"
                    );
                    assert!(
                        (0..3).all(|c| (v[c] - expected_v[c]).abs() <= tolerance),
                        "{mapping:?} ({x}, {y}): {v:?} {expected_v:?}"
                    );
                }
            }
        }
    }

    /// A lat-long's cells are closed forms over their blocks: the solid angle and the radiance
    /// weighted by it, from the probe crate's pixel solid angles, and the vector solid angle,
    /// the integral of (sin φ sin θ, cos θ, −cos φ sin θ) sin θ over the block's θ and φ (θ
    /// from +Y, φ = 0 at −Z, so that u = 0.25 looks along +X and the centre along +Z).
    #[test]
    fn latlong_cells_are_closed_forms_over_their_blocks() {
        // 62 × 31 leaves a last column and row of blocks only partly filled.
        for (w, h) in [(64, 32), (62, 31)] {
            check_latlong_cells(w, h, 2);
        }
    }

    fn check_latlong_cells(w: usize, h: usize, level: u32) {
        use std::f64::consts::PI;
        let image = HdrImage::from_fn(w, h, |x, y| {
            [1.0 + (x % 7) as f32, 0.5 + (y % 5) as f32, 0.1 * (x + y) as f32]
        });
        let probe = Probe::new(image.clone(), Mapping::LatLong, Rotation::IDENTITY).unwrap();
        let g = *probe.geometry();
        let cells = Cells::from_probe(&probe, level).unwrap();
        let (b, columns) = (1usize << level, w.div_ceil(1 << level));
        assert_eq!(cells.source().len(), columns * h.div_ceil(b), "{w}x{h}");
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-5 * y.abs().max(1e-4);
        for (k, &block) in cells.index.iter().enumerate() {
            let (bx, by) = (block as usize % columns, block as usize / columns);
            let (x1, y1) = (((bx + 1) * b).min(w), ((by + 1) * b).min(h));
            let pixels: Vec<(usize, usize)> =
                (by * b..y1).flat_map(|y| (bx * b..x1).map(move |x| (x, y))).collect();
            let omega: f64 = pixels.iter().map(|&(x, y)| g.solid_angle(x, y)).sum();
            let power = |c: usize| -> f64 {
                pixels.iter().map(|&(x, y)| image.get(x, y)[c] as f64 * g.solid_angle(x, y)).sum()
            };
            let (t0, t1) = (PI * (by * b) as f64 / h as f64, PI * y1 as f64 / h as f64);
            let (p0, p1) = (2.0 * PI * (bx * b) as f64 / w as f64, 2.0 * PI * x1 as f64 / w as f64);
            let a = 0.5 * ((t1 - t1.sin() * t1.cos()) - (t0 - t0.sin() * t0.cos()));
            let bb = 0.5 * (t1.sin().powi(2) - t0.sin().powi(2));
            let v = [a * (p0.cos() - p1.cos()), bb * (p1 - p0), -a * (p1.sin() - p0.sin())];
            let source = cells.source();
            // The convention is the probe crate's: the cell looks toward its block's centre,
            // within the pull of sin θ toward the equator, the most at the poles (0.063 rad
            // in these 22.5° blocks; a sign flipped in φ puts it 0.45 rad away).
            let centre = |lo: usize, hi: usize| (lo + hi) as f32 / 2.0;
            let (centre, _) = g.direction_and_density(centre(bx * b, x1), centre(by * b, y1)).unwrap();
            let angle = glam::Vec3::from(source.direction[k]).angle_between(centre.vec());
            assert!(angle < 0.1, "{w}x{h} cell {k}: {angle} rad from its block's centre");
            assert!(close(source.solid_angle[k] as f64, omega), "{w}x{h} cell {k}: solid angle");
            for c in 0..3 {
                let radiance = power(c) / omega;
                assert!(
                    close(source.radiance[k][c] as f64, radiance),
                    "{w}x{h} cell {k}, channel {c}: radiance"
                );
                let scale = omega.max(v[c].abs());
                assert!(
                    (source.vector[c][k] as f64 - v[c]).abs() <= 1e-5 * scale,
                    "{w}x{h} cell {k}: vector {c}"
                );
            }
        }
    }

    /// A coarsened level matches the same level read from the pixels, which sums each block's
    /// pixels directly: lat-long, a cube strip and a mirror ball, whose invalid corners leave
    /// holes in the grid of blocks.
    #[test]
    fn a_coarsened_level_is_the_level_read_from_the_pixels() {
        for (mapping, w, h) in
            [(Mapping::LatLong, 256, 128), (Mapping::CubeStrip, 32, 192), (Mapping::MirrorBall, 96, 96)]
        {
            let image = HdrImage::from_fn(w, h, |x, y| {
                [1.0 + (x % 7) as f32, 0.5 + (y % 5) as f32, 0.1 * (x + y) as f32]
            });
            let probe = Probe::new(image, mapping, Rotation::euler_xyz_degrees(10.0, 20.0, 30.0)).unwrap();
            let fine = Cells::from_probe(&probe, 1).unwrap();
            let coarse = fine.coarsen(3, probe.geometry()).unwrap();
            let direct = Cells::from_probe(&probe, 3).unwrap();
            assert_eq!(coarse.index, direct.index, "{mapping:?}");
            let (a, b) = (coarse.source(), direct.source());
            for i in 0..a.len() {
                let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * y.abs().max(1e-3);
                assert!(close(a.solid_angle[i], b.solid_angle[i]), "{mapping:?} {i}");
                assert!((0..3).all(|c| close(a.radiance[i][c], b.radiance[i][c])), "{mapping:?} {i}");
                assert!((0..3).all(|c| close(a.vector[c][i], b.vector[c][i])), "{mapping:?} {i}");
            }
        }
    }

    /// The remainder's cells made from the probe's by summing again only the changed blocks
    /// are, bit for bit, the cells read from the remainder's pixels; and they do differ from
    /// the probe's, so the test sees a block that was not summed again.
    #[test]
    fn cells_with_changes_are_the_cells_of_the_changed_probe() {
        for (mapping, w, h) in [(Mapping::LatLong, 256, 128), (Mapping::MirrorBall, 96, 96)] {
            let image = HdrImage::from_fn(w, h, |x, y| {
                // A sky with a three-pixel-wide sun across a block edge.
                let sun = (w / 3 - 1..w / 3 + 2).contains(&x) && (h / 3 - 1..h / 3 + 2).contains(&y);
                if sun {
                    [5e3, 4e3, 3e3]
                } else {
                    [0.5 + (x % 7) as f32 * 0.1, 0.4, 0.3 + (y % 5) as f32 * 0.1]
                }
            });
            let probe = Probe::new(image, mapping, Rotation::euler_xyz_degrees(10.0, 20.0, 30.0)).unwrap();
            let split = crate::split(&probe, &Default::default()).unwrap();
            assert!(!split.sources.is_empty(), "{mapping:?}: the sun was not found");
            let cells = Cells::from_probe(&probe, 2).unwrap();
            let changed = cells.with_changes(&probe, &split.changes).unwrap();
            let direct = Cells::from_probe(&split.remainder(&probe).unwrap(), 2).unwrap();
            assert_eq!(changed.index, direct.index, "{mapping:?}");
            assert_eq!(changed.source().radiance, direct.source().radiance, "{mapping:?}");
            assert_ne!(changed.source().radiance, cells.source().radiance, "{mapping:?}");
            // Coarsened through the list of changes, as the remainder's own cells coarsen.
            let list = cells.changed(&probe, &split.changes).unwrap();
            let coarse = cells.coarsen_changed(&list, 3, probe.geometry()).unwrap();
            let direct = direct.coarsen(3, probe.geometry()).unwrap();
            assert_eq!(coarse.index, direct.index, "{mapping:?}");
            assert_eq!(coarse.source().radiance, direct.source().radiance, "{mapping:?}");
            assert_eq!(coarse.source().solid_angle, direct.source().solid_angle, "{mapping:?}");
            // Of two changes to one pixel, or to one cell, the last holds, as it would written
            // in turn.
            let (i, l) = split.changes[0];
            let last = cells.changed(&probe, &[(i, l)]).unwrap();
            assert_eq!(cells.changed(&probe, &[(i, [1e3; 3]), (i, l)]).unwrap(), last, "{mapping:?}");
            assert_ne!(cells.changed(&probe, &[(i, l), (i, [1e3; 3])]).unwrap(), last, "{mapping:?}");
            let (k, l) = list[0];
            let twice = cells.coarsen_changed(&[(k, [1e3; 3]), (k, l)], 3, probe.geometry()).unwrap();
            let once = cells.coarsen_changed(&[(k, l)], 3, probe.geometry()).unwrap();
            assert_eq!(twice.source().radiance, once.source().radiance, "{mapping:?}");
        }
    }
}
