//! Camera-space rasterisation with a depth buffer and perspective-correct barycentrics. It uses
//! the same triangle setup and fill rule as the UV rasteriser.

use crate::par::prelude::*;
use glam::{Mat4, Vec3, Vec4};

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
        return Err(crate::Error::Invalid(
            "camera".into(),
            format!("image size {width}x{height} is empty or too large"),
        ));
    }
    let n = width * height;
    let mut depth = vec![1.0f32; n];
    let mut triangle = vec![NO_TRIANGLE; n];
    let mut barycentrics = vec![[0.0f32; 3]; n];
    // Screen-space triangles after clipping, each with its corners' clip w and barycentrics.
    struct Piece {
        id: u32,
        setup: Setup,
        inv_w: [f32; 3],
        z: [f32; 3],
        bary: [Vec3; 3],
    }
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
                (
                    [
                        (x * 0.5 + 0.5) * width as f32 - (offset.0 - 0.5),
                        (0.5 - y * 0.5) * height as f32 - (offset.1 - 0.5),
                    ],
                    1.0 / w,
                    v.clip.z / w,
                )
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
    // Rows are independent: each thread owns a band and walks the pieces in order.
    const BAND: usize = 16;
    depth
        .par_chunks_mut(BAND * width)
        .zip(triangle.par_chunks_mut(BAND * width))
        .zip(barycentrics.par_chunks_mut(BAND * width))
        .enumerate()
        .for_each(|(band, ((depth, tri), bary))| {
            let y0 = band * BAND;
            let rows = depth.len() / width;
            for p in &pieces {
                let b = p.setup.bbox;
                if b[3] < y0 || b[1] >= y0 + rows {
                    continue;
                }
                for y in b[1].max(y0)..=b[3].min(y0 + rows - 1) {
                    // Edge functions at the row's first pixel centre, stepped a pixel at a time.
                    let (sx, sy) =
                        crate::setup::sample_point(b[0], y, crate::setup::CENTRE, crate::setup::CENTRE);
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
                        let i = (y - y0) * width + x;
                        if z.is_nan() || z >= depth[i] || z < 0.0 {
                            continue;
                        }
                        let q = [s[0] * p.inv_w[0], s[1] * p.inv_w[1], s[2] * p.inv_w[2]];
                        let sum = q[0] + q[1] + q[2];
                        if sum.is_nan() || sum <= 0.0 {
                            continue;
                        }
                        let piece = (q[0] * p.bary[0] + q[1] * p.bary[1] + q[2] * p.bary[2]) / sum;
                        depth[i] = z;
                        tri[i] = p.id;
                        bary[i] = piece.to_array();
                    }
                }
            }
        });
    Ok(CameraRaster { width, height, depth, triangle, barycentrics })
}
