//! Camera-space rasterisation with a depth buffer and perspective-correct barycentrics. It uses
//! the same triangle setup and fill rule as the UV rasteriser.

use glam::{Mat4, Vec3, Vec4};
use relume_probe::par::prelude::*;

use crate::mesh::Mesh;
use crate::setup::Setup;
use crate::uv::NO_TRIANGLE;

/// What each pixel sees.
#[derive(Clone, Debug)]
pub struct CameraRaster {
    /// Width.
    pub width: usize,
    /// Height.
    pub height: usize,
    /// Depth in [0, 1] (glam's `perspective_rh` convention), 1 where nothing was drawn.
    pub depth: Vec<f32>,
    /// The visible triangle, or [`NO_TRIANGLE`].
    pub triangle: Vec<u32>,
    /// Perspective-correct barycentrics of the visible triangle's corners.
    pub barycentrics: Vec<[f32; 3]>,
}

/// A clip-space vertex and its barycentrics with respect to the original triangle.
#[derive(Clone, Copy)]
struct ClipVertex {
    clip: Vec4,
    bary: Vec3,
}

/// Clips a polygon to the near plane z ≥ 0 of `perspective_rh` clip space.
fn clip_near(poly: &[ClipVertex]) -> Vec<ClipVertex> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let (da, db) = (a.clip.z, b.clip.z);
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            out.push(ClipVertex { clip: a.clip.lerp(b.clip, t), bary: a.bary.lerp(b.bary, t) });
        }
    }
    out
}

/// A screen-space triangle after clipping, with its corners' 1/w, depth and barycentrics in
/// the original triangle.
struct Piece {
    id: u32,
    setup: Setup,
    inv_w: [f32; 3],
    z: [f32; 3],
    bary: [Vec3; 3],
}

/// Rasterises `mesh` as seen through `clip_from_world` (a `perspective_rh` projection times a
/// view matrix) at `width × height`, sampling each pixel at `offset` within it ((½, ½) is the
/// centre; a renderer passes stratified offsets for anti-aliasing). Both faces are drawn.
pub fn rasterize_camera(
    mesh: &Mesh,
    clip_from_world: Mat4,
    width: usize,
    height: usize,
    offset: (f32, f32),
) -> Result<CameraRaster, crate::Error> {
    mesh.validate()?;
    if width == 0 || height == 0 || width.saturating_mul(height) > 1 << 28 {
        return Err(crate::Error::new(
            "camera",
            crate::ErrorKind::TooLarge,
            format!("image size {width}x{height} is empty or too large"),
        ));
    }
    let n = width * height;
    let mut raster = CameraRaster {
        width,
        height,
        depth: vec![1.0f32; n],
        triangle: vec![NO_TRIANGLE; n],
        barycentrics: vec![[0.0f32; 3]; n],
    };
    let pieces = clip_pieces(mesh, clip_from_world, width, height, offset);
    draw(&pieces, &mut raster);
    Ok(raster)
}

/// Every triangle clipped to the near plane, projected and fanned into screen triangles.
fn clip_pieces(
    mesh: &Mesh,
    clip_from_world: Mat4,
    width: usize,
    height: usize,
    offset: (f32, f32),
) -> Vec<Piece> {
    let mut pieces = Vec::new();
    for (id, t) in mesh.triangles.iter().enumerate() {
        let poly: Vec<ClipVertex> = (0..3)
            .map(|k| ClipVertex {
                clip: clip_from_world * mesh.positions[t[k] as usize].extend(1.0),
                bary: Vec3::AXES[k],
            })
            .collect();
        let poly = clip_near(&poly);
        if poly.len() < 3 {
            continue;
        }
        let screen: Vec<([f32; 2], f32, f32)> = poly
            .iter()
            .map(|v| {
                let w = v.clip.w.max(1e-20);
                let (x, y) = (v.clip.x / w, v.clip.y / w);
                let px = (x * 0.5 + 0.5) * width as f32 - (offset.0 - 0.5);
                let py = (0.5 - y * 0.5) * height as f32 - (offset.1 - 0.5);
                ([px, py], 1.0 / w, v.clip.z / w)
            })
            .collect();
        for k in 1..poly.len() - 1 {
            let idx = [0, k, k + 1];
            let Some(setup) = Setup::new(idx.map(|i| screen[i].0), width, height) else { continue };
            pieces.push(Piece {
                id: id as u32,
                setup,
                inv_w: idx.map(|i| screen[i].1),
                z: idx.map(|i| screen[i].2),
                bary: idx.map(|i| poly[i].bary),
            });
        }
    }
    pieces
}

/// Rows per parallel band.
const BAND: usize = 16;

/// Depth-tests every piece into the raster; rows are independent, so each thread owns a band
/// and walks the pieces in order.
fn draw(pieces: &[Piece], raster: &mut CameraRaster) {
    let width = raster.width;
    raster
        .depth
        .par_chunks_mut(BAND * width)
        .zip(raster.triangle.par_chunks_mut(BAND * width))
        .zip(raster.barycentrics.par_chunks_mut(BAND * width))
        .enumerate()
        .for_each(|(band, ((depth, tri), bary))| {
            let y0 = band * BAND;
            let rows = depth.len() / width;
            for p in pieces {
                let b = p.setup.bbox;
                if b[3] < y0 || b[1] >= y0 + rows {
                    continue;
                }
                for y in b[1].max(y0)..=b[3].min(y0 + rows - 1) {
                    let row = (y - y0) * width;
                    draw_row(
                        p,
                        y,
                        &mut depth[row..row + width],
                        &mut tri[row..row + width],
                        &mut bary[row..row + width],
                    );
                }
            }
        });
}

/// One piece's pixels in row `y`.
fn draw_row(p: &Piece, y: usize, depth: &mut [f32], tri: &mut [u32], bary: &mut [[f32; 3]]) {
    let b = p.setup.bbox;
    // Edge functions at the row's first pixel centre, stepped a pixel at a time.
    let (sx, sy) = crate::setup::sample_point(b[0], y, crate::setup::CENTRE, crate::setup::CENTRE);
    let mut next = p.setup.edges_at(sx, sy);
    for x in b[0]..=b[2] {
        let here = next;
        next = next.offset(crate::setup::ONE, 0);
        if !here.inside() {
            continue;
        }
        let s = here.barycentrics(&p.setup);
        // Depth z/w is affine in screen space; attributes need the 1/w weighting.
        let z = s[0] * p.z[0] + s[1] * p.z[1] + s[2] * p.z[2];
        if z.is_nan() || z >= depth[x] || z < 0.0 {
            continue;
        }
        let q = [s[0] * p.inv_w[0], s[1] * p.inv_w[1], s[2] * p.inv_w[2]];
        let sum = q[0] + q[1] + q[2];
        if sum.is_nan() || sum <= 0.0 {
            continue;
        }
        let piece = (q[0] * p.bary[0] + q[1] * p.bary[1] + q[2] * p.bary[2]) / sum;
        depth[x] = z;
        tri[x] = p.id;
        bary[x] = piece.to_array();
    }
}
