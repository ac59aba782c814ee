//! UV-space rasterisation: for every texel of the texture, the surface point and normal.

use std::num::NonZeroU32;

use glam::{Vec2, Vec3};
use relume_probe::par::prelude::*;

use crate::mesh::{Mesh, face_normal};
use crate::setup::{CENTRE, Setup, sample_point};
use crate::{Error, ErrorKind};

/// No triangle: a texel of a camera raster that nothing covers, and the rasterisers' working
/// value.
pub const NO_TRIANGLE: u32 = u32::MAX;

/// What to do with UVs outside [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UvRange {
    /// Wrap them around, as a repeating texture does: OBJ's and glTF's default. A triangle is
    /// drawn in every tile of the texture plane that it touches.
    #[default]
    Wrap,
    /// Keep only the part inside [0, 1], as a renderer that bakes into one tile does.
    Clip,
    /// Fail with their count.
    Reject,
}

/// Options for [`rasterize`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RasterOptions {
    /// Texture width.
    pub width: usize,
    /// Texture height.
    pub height: usize,
    /// UVs outside [0, 1].
    pub uv_range: UvRange,
    /// Texels of gutter grown around the covered ones.
    pub gutter: usize,
    /// Coverage sub-samples per axis (4: 16 per texel).
    pub samples_per_axis: usize,
    /// Whether each texel's world position is kept.
    pub positions: Positions,
}

/// Whether a raster keeps its texels' world positions: the mesh's own shadows and light need
/// them, the albedo solve and relighting without visibility do not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Positions {
    /// Kept in [`UvRaster::position`].
    #[default]
    Keep,
    /// Not computed: [`UvRaster::position`] is empty, 12 bytes per texel saved. Such a raster
    /// cannot be traced for visibility.
    Skip,
}

impl RasterOptions {
    /// Defaults for a `width × height` texture: UVs wrap, an 8-texel gutter, 4 × 4 coverage
    /// samples.
    pub fn new(width: usize, height: usize) -> RasterOptions {
        RasterOptions {
            width,
            height,
            uv_range: UvRange::Wrap,
            gutter: 8,
            samples_per_axis: 4,
            positions: Positions::Keep,
        }
    }
}

/// Counts the rasteriser reports; none of them is silent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RasterStats {
    /// Vertices in the mesh.
    pub vertices: usize,
    /// Triangles in the mesh.
    pub triangles: usize,
    /// Texels whose centre a triangle covers.
    pub texels_covered: usize,
    /// Texels with some coverage but an uncovered centre (edge texels).
    pub texels_partial: usize,
    /// Texels whose centre more than one triangle covers.
    pub texels_overlapping: usize,
    /// Triangles skipped for zero UV area or zero 3-D area.
    pub degenerate_triangles: usize,
    /// Texture coordinates outside [0, 1].
    pub uv_out_of_range: usize,
    /// Triangles with a corner outside [0, 1]: they cross the texture's border, and wrap or
    /// are clipped there.
    pub triangles_crossing_border: usize,
    /// Texels filled by gutter dilation.
    pub texels_gutter: usize,
}

/// The result: one entry per texel, row-major, row 0 at the top of the texture (v = 0).
#[derive(Clone, Debug)]
pub struct UvRaster {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Covered fraction of each texel, from the coverage sub-samples.
    pub coverage: Vec<f32>,
    /// The triangle that owns each texel, plus one; `None` where nothing covers it. The empty
    /// texels are all-zero bytes, so their pages are never written (read it through
    /// [`UvRaster::triangle`]).
    owner: Vec<Option<NonZeroU32>>,
    /// World position (zero where nothing covers; gutter texels copy their neighbours); empty
    /// when the raster was made with [`Positions::Skip`].
    /// Plain arrays, so that the empty part of a texture costs no writes at all.
    pub position: Vec<[f32; 3]>,
    /// Interpolated, normalised normal (zero where nothing covers).
    pub normal: Vec<[f32; 3]>,
    /// Whether more than one triangle covers the texel centre.
    pub overlap: Vec<bool>,
    /// Whether the texel was filled by gutter dilation.
    pub gutter: Vec<bool>,
    /// The counts.
    pub stats: RasterStats,
}

impl UvRaster {
    /// The triangle that owns texel `i`: the one over its centre, or for a texel covered in
    /// part, the one with the most coverage samples.
    pub fn triangle(&self, i: usize) -> Option<u32> {
        self.owner[i].map(|t| t.get() - 1)
    }

    /// Whether a triangle covers texel `i`, wholly or in part.
    pub fn is_covered(&self, i: usize) -> bool {
        self.owner[i].is_some()
    }

    /// Whether texel `i` holds surface data (covered, partly covered, or gutter).
    pub fn has_data(&self, i: usize) -> bool {
        self.is_covered(i) || self.gutter[i]
    }

    /// The number of texels, `width × height`.
    pub fn texels(&self) -> usize {
        self.owner.len()
    }
}

/// Rows per parallel band.
const BAND: usize = 8;

/// Per-texel state while rasterising a band.
#[derive(Clone, Copy)]
struct Texel {
    hits: u16,
    centre: u32,
    /// Barycentrics of the centre in the owning triangle, from the exact edge functions.
    bary: [f32; 3],
    centre_count: u8,
    best: u32,
    best_hits: u16,
}

const EMPTY: Texel =
    Texel { hits: 0, centre: NO_TRIANGLE, bary: [0.0; 3], centre_count: 0, best: NO_TRIANGLE, best_hits: 0 };

/// Rasterises `mesh` in UV space.
///
/// A texel belongs to the triangle that covers its centre, by the top-left rule, so a shared
/// edge is never written twice. Where islands overlap, the lowest triangle index wins and the
/// texel is flagged. A texel whose centre no triangle covers but whose coverage samples some do
/// takes the triangle with the most samples, evaluated at the centre with clamped barycentrics.
pub fn rasterize(mesh: &Mesh, options: &RasterOptions) -> Result<UvRaster, Error> {
    mesh.validate()?;
    let (w, h) = (options.width, options.height);
    if w == 0 || h == 0 || w.saturating_mul(h) > 1 << 28 {
        return Err(Error::new(
            "raster",
            ErrorKind::TooLarge,
            format!("texture size {w}x{h} is empty or more than 2^28 texels"),
        ));
    }
    let mut stats =
        RasterStats { vertices: mesh.positions.len(), triangles: mesh.triangles.len(), ..Default::default() };
    stats.uv_out_of_range = uvs_out_of_range(mesh);
    stats.triangles_crossing_border =
        mesh.triangles.iter().filter(|t| t.iter().any(|&i| outside(mesh.uvs[i as usize]))).count();
    if stats.uv_out_of_range > 0 && options.uv_range == UvRange::Reject {
        return Err(Error::new(
            "mesh",
            ErrorKind::UvOutOfRange,
            format!("{} texture coordinates lie outside [0, 1]", stats.uv_out_of_range),
        ));
    }
    let (setups, degenerate) = setup_triangles(mesh, options);
    stats.degenerate_triangles = degenerate;
    if degenerate == mesh.triangles.len() {
        let why = match mesh.triangles.len() {
            0 => "it has no triangles".to_string(),
            n => format!("all {n} triangles are degenerate (zero area in UV or in 3-D)"),
        };
        return Err(Error::invalid("mesh", why));
    }
    let mut raster = UvRaster {
        width: w,
        height: h,
        coverage: vec![0.0; w * h],
        owner: vec![None; w * h],
        position: match options.positions {
            Positions::Keep => vec![[0.0; 3]; w * h],
            Positions::Skip => Vec::new(),
        },
        normal: vec![[0.0; 3]; w * h],
        overlap: vec![false; w * h],
        gutter: vec![false; w * h],
        stats,
    };
    rasterize_bands(mesh, options, &setups, &mut raster);
    dilate(&mut raster, options.gutter);
    Ok(raster)
}

/// Texture coordinates outside [0, 1] that some triangle uses.
fn uvs_out_of_range(mesh: &Mesh) -> usize {
    let mut used = vec![false; mesh.uvs.len()];
    for t in &mesh.triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    mesh.uvs.iter().zip(&used).filter(|(uv, u)| **u && outside(**uv)).count()
}

/// Whether a texture coordinate lies outside [0, 1]².
fn outside(uv: Vec2) -> bool {
    uv.x < 0.0 || uv.x > 1.0 || uv.y < 0.0 || uv.y > 1.0
}

/// Every non-degenerate triangle set up once per wrap shift, with its index; and how many
/// triangles were degenerate.
fn setup_triangles(mesh: &Mesh, options: &RasterOptions) -> (Vec<(u32, Setup)>, usize) {
    let (w, h) = (options.width, options.height);
    let mut setups = Vec::new();
    let mut degenerate = 0;
    for (id, t) in mesh.triangles.iter().enumerate() {
        let uv = t.map(|i| mesh.uvs[i as usize]);
        let p = t.map(|i| mesh.positions[i as usize]);
        let uv_area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
        if uv_area == 0.0 || face_normal(p).is_none() || !uv_area.is_finite() {
            degenerate += 1;
            continue;
        }
        for shift in shifts(uv, options.uv_range) {
            let px = uv.map(|q| [(q.x + shift.x) * w as f32, (q.y + shift.y) * h as f32]);
            if let Some(setup) = Setup::new(px, w, h) {
                setups.push((id as u32, setup));
            }
        }
    }
    (setups, degenerate)
}

/// Rasterises the set-up triangles in parallel row bands. Each band rasterises its triangles
/// into a small local buffer that stays in cache, then resolves its texels straight into the
/// output rows it owns.
fn rasterize_bands(mesh: &Mesh, options: &RasterOptions, setups: &[(u32, Setup)], raster: &mut UvRaster) {
    let w = options.width;
    let s = options.samples_per_axis.clamp(1, 16);
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); options.height.div_ceil(BAND)];
    for (k, (_, st)) in setups.iter().enumerate() {
        for band in st.bbox[1] / BAND..=st.bbox[3] / BAND {
            bins[band].push(k);
        }
    }
    // Skipped positions are an empty array: each band then writes none.
    let positions: Vec<Option<&mut [[f32; 3]]>> = if raster.position.is_empty() {
        (0..options.height.div_ceil(BAND)).map(|_| None).collect()
    } else {
        raster.position.chunks_mut(BAND * w).map(Some).collect()
    };
    let counts: Vec<[usize; 3]> = raster
        .coverage
        .par_chunks_mut(BAND * w)
        .zip(raster.owner.par_chunks_mut(BAND * w))
        .zip(positions)
        .zip(raster.normal.par_chunks_mut(BAND * w))
        .zip(raster.overlap.par_chunks_mut(BAND * w))
        .enumerate()
        .map(|(band, ((((coverage, owner), position), normal), overlap))| {
            let y0 = band * BAND;
            let rows = coverage.len() / w;
            let mut texels = vec![EMPTY; rows * w];
            for &k in &bins[band] {
                let (id, st) = &setups[k];
                rasterize_band(st, *id, y0, rows, w, s, 256 / s as i64, &mut texels);
            }
            let out = BandOut { coverage, owner, position, normal, overlap };
            resolve_band(mesh, options, y0, &texels, out)
        })
        .collect();
    for c in counts {
        raster.stats.texels_covered += c[0];
        raster.stats.texels_partial += c[1];
        raster.stats.texels_overlapping += c[2];
    }
}

/// One band's rows of the output arrays.
struct BandOut<'a> {
    coverage: &'a mut [f32],
    owner: &'a mut [Option<NonZeroU32>],
    position: Option<&'a mut [[f32; 3]]>,
    normal: &'a mut [[f32; 3]],
    overlap: &'a mut [bool],
}

/// Writes a band's resolved texels; returns its covered, partial and overlapping counts.
fn resolve_band(
    mesh: &Mesh,
    options: &RasterOptions,
    y0: usize,
    texels: &[Texel],
    mut out: BandOut,
) -> [usize; 3] {
    let (w, h) = (options.width, options.height);
    let per_texel = (options.samples_per_axis.clamp(1, 16).pow(2)) as f32;
    let mut counts = [0usize; 3];
    for (i, t) in texels.iter().enumerate() {
        // Untouched texels keep the outputs' defaults; not writing them leaves their zeroed
        // pages unwritten.
        if t.hits == 0 && t.centre == NO_TRIANGLE {
            continue;
        }
        out.coverage[i] = (t.hits as f32 / per_texel).min(1.0);
        // Only the few overlapping texels are written, so the flags' pages stay unwritten.
        if t.centre_count > 1 {
            out.overlap[i] = true;
        }
        let id = if t.centre != NO_TRIANGLE { t.centre } else { t.best };
        out.owner[i] = (id != NO_TRIANGLE).then(|| NonZeroU32::MIN.saturating_add(id));
        counts[0] += usize::from(t.centre != NO_TRIANGLE);
        counts[1] += usize::from(t.centre == NO_TRIANGLE && t.best != NO_TRIANGLE);
        counts[2] += usize::from(t.centre_count > 1);
        if id == NO_TRIANGLE {
            continue;
        }
        let tri = mesh.triangles[id as usize];
        let b = if t.centre != NO_TRIANGLE {
            t.bary
        } else {
            let uv = tri.map(|k| mesh.uvs[k as usize]);
            let (x, y) = (i % w, y0 + i / w);
            let centre = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
            clamped_barycentrics(uv, centre, options.uv_range)
        };
        let p = tri.map(|k| mesh.positions[k as usize]);
        let n = tri.map(|k| mesh.normals[k as usize]);
        if let Some(position) = out.position.as_deref_mut() {
            position[i] = (b[0] * p[0] + b[1] * p[1] + b[2] * p[2]).to_array();
        }
        out.normal[i] = (b[0] * n[0] + b[1] * n[1] + b[2] * n[2]).normalize_or_zero().to_array();
    }
    counts
}

/// Rasterises one triangle into the band's texels `out` (rows `y0 .. y0 + rows`).
#[allow(clippy::too_many_arguments)]
fn rasterize_band(
    st: &Setup,
    id: u32,
    y0: usize,
    rows: usize,
    w: usize,
    s: usize,
    step: i64,
    out: &mut [Texel],
) {
    for y in st.bbox[1].max(y0)..=st.bbox[3].min(y0 + rows - 1) {
        // Edge functions at the row's first texel corner, stepped one texel at a time.
        let (rx, ry) = sample_point(st.bbox[0], y, 0, 0);
        let mut corner = st.edges_at(rx, ry);
        for x in st.bbox[0]..=st.bbox[2] {
            let t = &mut out[(y - y0) * w + x];
            // All four corners strictly inside: the convex triangle holds the texel.
            let full = corner.strictly_inside()
                && corner.offset(256, 0).strictly_inside()
                && corner.offset(0, 256).strictly_inside()
                && corner.offset(256, 256).strictly_inside();
            let at_centre = corner.offset(CENTRE, CENTRE);
            let (centre, hits) = if full {
                (true, (s * s) as u16)
            } else {
                (at_centre.inside(), corner.count_inside(s, step))
            };
            corner = corner.offset(256, 0);
            if hits == 0 && !centre {
                continue;
            }
            t.hits = t.hits.saturating_add(hits);
            if centre {
                if t.centre == NO_TRIANGLE {
                    t.centre = id;
                    t.bary = at_centre.barycentrics(st);
                }
                t.centre_count = t.centre_count.saturating_add(1);
            } else if hits > t.best_hits {
                t.best = id;
                t.best_hits = hits;
            }
        }
    }
}

/// The most tiles of the texture plane one triangle is drawn in, per axis: a UV range wider
/// than this repeats a texture more often than any texel could show.
const MAX_TILES: i32 = 64;

/// Integer offsets to draw a triangle at: its own place, or with wrapping, every tile of the
/// texture plane its bounding box touches, so that a triangle across a border (u from −0.05 to
/// 0.1) lands on both sides of the texture.
fn shifts(uv: [Vec2; 3], range: UvRange) -> Vec<Vec2> {
    if range != UvRange::Wrap {
        return vec![Vec2::ZERO];
    }
    let lo = uv.iter().fold(Vec2::MAX, |a, b| a.min(*b));
    let hi = uv.iter().fold(Vec2::MIN, |a, b| a.max(*b));
    // Shift d puts the box at [lo + d, hi + d]; it touches (0, 1) when −hi < d < 1 − lo.
    let span = |lo: f32, hi: f32| {
        let first = (-hi).floor().clamp(-1e6, 1e6) as i32;
        let last = (1.0 - lo).ceil().clamp(-1e6, 1e6) as i32;
        first..=last.min(first + MAX_TILES)
    };
    let mut out = Vec::new();
    for dy in span(lo.y, hi.y) {
        for dx in span(lo.x, hi.x) {
            let d = Vec2::new(dx as f32, dy as f32);
            if lo.x + d.x < 1.0 && hi.x + d.x > 0.0 && lo.y + d.y < 1.0 && hi.y + d.y > 0.0 {
                out.push(d);
            }
        }
    }
    out
}

/// Barycentrics of `p` in the UV triangle, clamped onto the triangle: a partly covered edge
/// texel reads the nearest surface point rather than extrapolating past the edge.
fn clamped_barycentrics(uv: [Vec2; 3], p: Vec2, range: UvRange) -> [f32; 3] {
    let mut uv = uv;
    if range == UvRange::Wrap {
        // Bring the triangle next to p.
        let centroid = (uv[0] + uv[1] + uv[2]) / 3.0;
        let shift = (p - centroid).round();
        uv = uv.map(|q| q + shift);
    }
    let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
    let mut b = [
        (uv[2] - uv[1]).perp_dot(p - uv[1]) / area,
        (uv[0] - uv[2]).perp_dot(p - uv[2]) / area,
        (uv[1] - uv[0]).perp_dot(p - uv[0]) / area,
    ];
    if b.iter().any(|v| *v < 0.0) {
        for v in &mut b {
            *v = v.max(0.0);
        }
        let sum: f32 = b.iter().sum();
        b = if sum > 0.0 { b.map(|v| v / sum) } else { [1.0 / 3.0; 3] };
    }
    b
}

/// Grows the raster's position and normal into the gutter; see [`crate::dilate`].
fn dilate(raster: &mut UvRaster, passes: usize) {
    let (w, h) = (raster.width, raster.height);
    // Positions and normals grow in two passes over the same start, in place: the frontier
    // depends only on which texels hold data, so both fill the same texels, and no copy of
    // the two arrays (24 B per texel) is made.
    if passes == 0 {
        return;
    }
    let start: Vec<bool> = (0..w * h).into_par_iter().map(|i| raster.has_data(i)).collect();
    let mut filled = start.clone();
    let grown = crate::dilate::dilate(&mut raster.normal, &mut filled, w, h, passes, |around| {
        around.iter().fold(Vec3::ZERO, |s, n| s + Vec3::from(*n)).normalize_or_zero().to_array()
    });
    // Skipped positions are an empty array, which the dilation leaves alone.
    let mut filled = start;
    crate::dilate::dilate(&mut raster.position, &mut filled, w, h, passes, |around| {
        let sum = around.iter().fold(Vec3::ZERO, |s, p| s + Vec3::from(*p));
        (sum / around.len().max(1) as f32).to_array()
    });
    for &i in &grown {
        raster.gutter[i] = true;
    }
    raster.stats.texels_gutter = raster.gutter.iter().filter(|g| **g).count();
}
