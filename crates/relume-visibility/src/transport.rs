//! The light a mesh throws on itself. For each texel with geometry above it, which surface
//! points its hemisphere sees is decided once, by closest-hit rays, and kept as a sparse map
//! from a radiance texture to E_ind/π: delighting applies it once to the captured radiance,
//! relighting applies it once per bounce.

use std::time::{Duration, Instant};

use glam::{Vec2, Vec3};
use relume_prefilter::Rgb;
use relume_probe::luminance;
use relume_probe::par::prelude::*;
use relume_raster::{Mesh, NO_TRIANGLE, UvRaster};

use crate::{Class, Occluders, Visibility};

/// Directions over the whole sphere that a gather point's hemisphere is sampled in, a
/// spherical Fibonacci set: about 256 above any plane, each of 1/512 of the sphere. On Mitsuba's
/// bake of Spot, 1024 change the delit albedo's mean error by 0.03%.
pub const GATHER_DIRECTIONS: usize = 512;

/// Gather points lie on a grid of one per this many texels of the texture's width (at least
/// one per texel): indirect light is smooth, and its cost stays that of a 128² texture. On
/// Mitsuba's bake of Spot at 512², a grid of 256 costs four times the rays for 0.08% of mean
/// albedo error.
const GATHER_GRID: usize = 128;

/// A texel between gather points reads them only when their normals are within 25° of its own...
const SAME_SURFACE_COS: f32 = 0.9;

/// ...and they lie within this many grid cells of world distance, so that an island beside it
/// in the texture, but elsewhere on the mesh, is not read.
const SAME_SURFACE_CELLS: f32 = 2.0;

/// A texel whose usable corners carry less bilinear weight than this gathers for itself.
const MIN_CORNER_WEIGHT: f32 = 0.25;

/// One texel a gather point reads, with its weight: the hit's share of max(0, n·ω) over the
/// hemisphere, times its bilinear weight.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Tap {
    texel: u32,
    weight: f32,
}

/// A texel between gather points: where it reads its four corners, with their weights.
type Corners = [(u32, f32); 4];

/// A corner a texel between gather points reads: a gather point, or [`ZERO`] for a covered
/// texel with nothing above it.
const ZERO: u32 = u32::MAX;

/// A mesh's light transport onto itself, on a UV raster.
#[derive(Clone, Debug)]
pub struct Transport {
    /// The texel of each gather point.
    points: Vec<u32>,
    /// Gather point `g`'s taps are `taps[offsets[g]..offsets[g + 1]]`.
    offsets: Vec<u32>,
    taps: Vec<Tap>,
    /// Per gather point, the share of its hemisphere weight read from filled texels (a hit
    /// whose footprint left the covered texels).
    filled: Vec<f32>,
    /// Texels read bilinearly from the gather points around them: the texel, then corners.
    between: Vec<(u32, Corners)>,
    texels: usize,
    /// What it took.
    pub stats: TransportStats,
}

/// Counts and time of building a [`Transport`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TransportStats {
    /// Texels that cast their own rays.
    pub points: usize,
    /// Texels read from the gather points around them.
    pub interpolated: usize,
    /// Closest-hit rays cast.
    pub rays: u64,
    /// Rays that hit the front of a face: light reaches the gather point from there.
    pub front_hits: u64,
    /// Directions that see the back of a face, or lie between the shading and the face plane
    /// (the surface itself, from behind): a one-sided diffuse surface sends nothing back.
    pub back_hits: u64,
    /// The cosine-weighted shares of the gather points' hemispheres that see the front and the
    /// back of the mesh, summed over gather points.
    pub front_weight: f64,
    /// See [`TransportStats::front_weight`].
    pub back_weight: f64,
    /// Front hits whose texture footprint has no covered texel near: they carry no light.
    pub lost_hits: u64,
    /// Front hits on faces left out of the texture's part ([`Occluders::around`]): they block
    /// light, and the light they send is not in the texture, so they carry none.
    pub outside_part_hits: u64,
    /// Time spent.
    pub time: Duration,
}

/// What one gather point needs.
struct Point {
    position: Vec3,
    n: Vec3,
    g: Vec3,
    sin_top: f32,
}

/// What one gather point found.
#[derive(Default)]
struct Gathered {
    taps: Vec<Tap>,
    filled: f32,
    front_weight: f32,
    back_weight: f32,
    rays: u64,
    front: u64,
    back: u64,
    lost: u64,
    outside_part: u64,
}

/// The texels between gather points for a texture `width` texels wide: one per 1/128 of it.
/// An atlas of several pages spaces them for its widest page, as that page alone would.
pub fn gather_stride(width: usize) -> usize {
    (width / GATHER_GRID).max(1)
}

impl Transport {
    /// The transport of `raster` (rasterised from `mesh`) onto itself, for the texels that
    /// `visibility` traced; every other texel receives no light from the mesh. Gather points
    /// lie [`gather_stride`] of the raster's width apart.
    ///
    /// # Panics
    /// If `raster` was made without positions ([`relume_raster::Positions::Skip`]).
    pub fn new(occluders: &Occluders, mesh: &Mesh, raster: &UvRaster, visibility: &Visibility) -> Transport {
        Transport::with_stride(occluders, mesh, raster, visibility, gather_stride(raster.width))
    }

    /// [`Transport::new`] with gather points `stride` texels apart (at least 1).
    ///
    /// # Panics
    /// If `raster` was made without positions ([`relume_raster::Positions::Skip`]).
    pub fn with_stride(
        occluders: &Occluders,
        mesh: &Mesh,
        raster: &UvRaster,
        visibility: &Visibility,
        stride: usize,
    ) -> Transport {
        let start = Instant::now();
        let (w, h) = (raster.width, raster.height);
        let stride = stride.max(1);
        let traced = |i: usize| visibility.class.get(i) == Some(&Class::Traced);
        let on_grid = |i: usize| (i % w).is_multiple_of(stride) && (i / w).is_multiple_of(stride);
        let reach = SAME_SURFACE_CELLS * stride as f32 * world_per_texel(mesh, raster);
        let corners: Vec<(u32, Option<Corners>)> = (0..w * h)
            .into_par_iter()
            .with_min_len(256)
            .filter(|&i| traced(i) && !on_grid(i))
            .map(|i| (i as u32, corners(raster, &traced, (i, stride), reach)))
            .collect();
        let mut points: Vec<u32> =
            (0..w * h).filter(|&i| traced(i) && on_grid(i)).map(|i| i as u32).collect();
        points.extend(corners.iter().filter(|(_, c)| c.is_none()).map(|(i, _)| *i));
        points.sort_unstable();
        let mut slot = vec![ZERO; w * h];
        for (g, &i) in points.iter().enumerate() {
            slot[i as usize] = g as u32;
        }
        let between: Vec<(u32, Corners)> = corners
            .into_iter()
            .filter_map(|(i, c)| {
                Some((i, c?.map(|(t, wt)| (if t == ZERO { ZERO } else { slot[t as usize] }, wt))))
            })
            .collect();
        let directions = fibonacci_sphere(GATHER_DIRECTIONS);
        let gathered: Vec<Gathered> = points
            .par_iter()
            .map(|&i| {
                let i = i as usize;
                // Every gather point is a traced texel, which a triangle covers.
                let face = raster.triangle(i).unwrap_or(NO_TRIANGLE);
                let point = Point {
                    position: Vec3::from(raster.position[i]),
                    n: Vec3::from(raster.normal[i]).normalize_or_zero(),
                    g: occluders.normal(face),
                    sin_top: visibility.face_bound.get(face as usize).copied().unwrap_or(1.0),
                };
                gather(occluders, mesh, raster, &point, &directions)
            })
            .collect();
        let mut stats =
            TransportStats { points: points.len(), interpolated: between.len(), ..Default::default() };
        let (mut offsets, mut taps, mut filled) = (vec![0u32], Vec::new(), Vec::with_capacity(points.len()));
        for g in gathered {
            stats.rays += g.rays;
            stats.front_hits += g.front;
            stats.back_hits += g.back;
            stats.lost_hits += g.lost;
            stats.outside_part_hits += g.outside_part;
            stats.front_weight += g.front_weight as f64;
            stats.back_weight += g.back_weight as f64;
            taps.extend(g.taps);
            offsets.push(taps.len() as u32);
            filled.push(g.filled);
        }
        stats.time = start.elapsed();
        Transport { points, offsets, taps, filled, between, texels: w * h, stats }
    }

    /// E_ind/π per texel: the light that `radiance` (per texel, the raster's size; what each
    /// surface point sends in every direction) brings to each texel by one bounce.
    pub fn gather(&self, radiance: &[Rgb<f32>]) -> Vec<Rgb<f32>> {
        let at_points: Vec<Rgb<f32>> = (0..self.points.len())
            .into_par_iter()
            .with_min_len(64)
            .map(|g| {
                let taps = &self.taps[self.offsets[g] as usize..self.offsets[g + 1] as usize];
                let mut sum = [0.0f32; 3];
                for tap in taps {
                    let l = radiance.get(tap.texel as usize).copied().unwrap_or([0.0; 3]);
                    for c in 0..3 {
                        sum[c] += tap.weight * l[c];
                    }
                }
                sum
            })
            .collect();
        self.spread(&at_points)
    }

    /// Per texel, the share of its hemisphere weight that reads filled texels, where a hit's
    /// footprint left the covered texels.
    pub fn filled_share(&self) -> Vec<f32> {
        let at_points: Vec<Rgb<f32>> = self.filled.iter().map(|f| [*f; 3]).collect();
        self.spread(&at_points).into_iter().map(|v| v[0]).collect()
    }

    /// Values at the gather points, written to their texels and read bilinearly by the texels
    /// between them.
    fn spread(&self, at_points: &[Rgb<f32>]) -> Vec<Rgb<f32>> {
        let mut out = vec![[0.0f32; 3]; self.texels];
        for (g, &i) in self.points.iter().enumerate() {
            out[i as usize] = at_points[g];
        }
        for (i, corners) in &self.between {
            let mut sum = [0.0f32; 3];
            for &(g, wt) in corners {
                if g != ZERO {
                    for c in 0..3 {
                        sum[c] += wt * at_points[g as usize][c];
                    }
                }
            }
            out[*i as usize] = sum;
        }
        out
    }
}

/// The bilinear corners of texel `i` on the gather grid of `stride` that lie on its surface,
/// their weights renormalised; `None` when too little of the weight is usable. A corner with
/// nothing above it contributes zero light, as [`ZERO`].
fn corners(
    raster: &UvRaster,
    traced: &(dyn Fn(usize) -> bool + Sync),
    (i, stride): (usize, usize),
    reach: f32,
) -> Option<Corners> {
    let (w, h) = (raster.width, raster.height);
    let (x, y) = (i % w, i / w);
    let (x0, y0) = (x - x % stride, y - y % stride);
    let (fx, fy) = ((x - x0) as f32 / stride as f32, (y - y0) as f32 / stride as f32);
    let (p, n) = (Vec3::from(raster.position[i]), Vec3::from(raster.normal[i]));
    let mut out = [(ZERO, 0.0f32); 4];
    let mut total = 0.0;
    for (k, (dx, dy, wt)) in
        [(0, 0, (1.0 - fx) * (1.0 - fy)), (1, 0, fx * (1.0 - fy)), (0, 1, (1.0 - fx) * fy), (1, 1, fx * fy)]
            .into_iter()
            .enumerate()
    {
        let (cx, cy) = (x0 + dx * stride, y0 + dy * stride);
        if cx >= w || cy >= h || wt == 0.0 {
            continue;
        }
        let j = cy * w + cx;
        let same = raster.is_covered(j)
            && Vec3::from(raster.normal[j]).dot(n) >= SAME_SURFACE_COS
            && Vec3::from(raster.position[j]).distance(p) <= reach;
        if same {
            out[k] = (if traced(j) { j as u32 } else { ZERO }, wt);
            total += wt;
        }
    }
    if total < MIN_CORNER_WEIGHT {
        return None;
    }
    Some(out.map(|(j, wt)| (j, wt / total)))
}

/// The median over triangles of the world length one texel spans.
fn world_per_texel(mesh: &Mesh, raster: &UvRaster) -> f32 {
    let texels = (raster.width * raster.height) as f32;
    let mut lengths: Vec<f32> = mesh
        .triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|k| mesh.positions[k as usize]);
            let [ua, ub, uc] = t.map(|k| mesh.uvs[k as usize]);
            let world = (b - a).cross(c - a).length() * 0.5;
            let uv = ((ub - ua).perp_dot(uc - ua) * 0.5).abs() * texels;
            (uv > 0.0 && world > 0.0).then(|| (world / uv).sqrt())
        })
        .collect();
    if lengths.is_empty() {
        return f32::INFINITY;
    }
    let k = lengths.len() / 2;
    *lengths.select_nth_unstable_by(k, f32::total_cmp).1
}

/// `count` unit directions spread evenly over the sphere, each standing for an equal area.
fn fibonacci_sphere(count: usize) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..count)
        .map(|k| {
            let z = 1.0 - (2 * k + 1) as f32 / count as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * k as f32;
            Vec3::new(r * phi.cos(), z, r * phi.sin())
        })
        .collect()
}

/// One gather point's rays: each direction above its shading plane weighs max(0, n·ω), and
/// those that hit the front of a face read the texels around the hit.
fn gather(occluders: &Occluders, mesh: &Mesh, raster: &UvRaster, p: &Point, directions: &[Vec3]) -> Gathered {
    let mut out = Gathered::default();
    if p.n == Vec3::ZERO || p.g == Vec3::ZERO {
        return out;
    }
    let mut total = 0.0f32;
    for d in directions {
        let cos = p.n.dot(*d);
        if cos <= 0.0 {
            continue;
        }
        total += cos;
        let up = p.g.dot(*d);
        if up <= 0.0 {
            out.back += 1;
            out.back_weight += cos;
            continue;
        }
        if up > p.sin_top {
            continue;
        }
        out.rays += 1;
        let Some(hit) = occluders.closest(p.position, p.g, *d) else { continue };
        if !hit.front {
            out.back += 1;
            out.back_weight += cos;
            continue;
        }
        out.front += 1;
        out.front_weight += cos;
        if !occluders.textured(hit.face) {
            out.outside_part += 1;
            continue;
        }
        let uv = uv_at(mesh, hit.face, hit.point);
        let near = Near { point: hit.point, reach: texel_reach(mesh, raster, hit.face) };
        match footprint(raster, uv, &near) {
            Some((taps, kept)) => {
                out.taps.extend(taps.into_iter().flatten().map(|t| Tap { weight: t.weight * cos, ..t }));
                out.filled += (1.0 - kept) * cos;
            }
            None => out.lost += 1,
        }
    }
    if total > 0.0 {
        for t in &mut out.taps {
            t.weight /= total;
        }
        out.filled /= total;
        out.front_weight /= total;
        out.back_weight /= total;
    }
    out.taps = merged(out.taps);
    out
}

/// Taps sorted by texel, those of one texel summed.
fn merged(mut taps: Vec<Tap>) -> Vec<Tap> {
    taps.sort_by_key(|t| t.texel);
    let mut out: Vec<Tap> = Vec::with_capacity(taps.len());
    for t in taps {
        match out.last_mut() {
            Some(last) if last.texel == t.texel => last.weight += t.weight,
            _ => out.push(t),
        }
    }
    out
}

/// The texture coordinates of `point` on mesh triangle `face`.
fn uv_at(mesh: &Mesh, face: u32, point: Vec3) -> Vec2 {
    let t = mesh.triangles[face as usize];
    let [a, b, c] = t.map(|k| mesh.positions[k as usize]);
    let (e1, e2, d) = (b - a, c - a, point - a);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let det = (d11 * d22 - d12 * d12).max(f32::MIN_POSITIVE);
    let v = ((d22 * d1 - d12 * d2) / det).clamp(0.0, 1.0);
    let w = ((d11 * d2 - d12 * d1) / det).clamp(0.0, 1.0 - v);
    let [ua, ub, uc] = t.map(|k| mesh.uvs[k as usize]);
    ua * (1.0 - v - w) + ub * v + uc * w
}

/// Where a hit lies, and how far from it a texel it reads may lie: texels further away belong
/// to another island of the texture that borders this one.
struct Near {
    point: Vec3,
    reach: f32,
}

/// Twice an upper bound on the world length one texel spans on mesh triangle `face`, in any
/// direction (the Frobenius norm of its UV-to-world Jacobian): a bilinear footprint's texels
/// lie within √2 texels of the lookup. Unbounded where the triangle's UVs are degenerate.
fn texel_reach(mesh: &Mesh, raster: &UvRaster, face: u32) -> f32 {
    let t = mesh.triangles[face as usize];
    let [a, b, c] = t.map(|k| mesh.positions[k as usize]);
    let size = Vec2::new(raster.width as f32, raster.height as f32);
    let [ua, ub, uc] = t.map(|k| mesh.uvs[k as usize] * size);
    let (d1, d2) = (ub - ua, uc - ua);
    let det = d1.perp_dot(d2);
    if det.abs() < 1e-12 {
        return f32::INFINITY;
    }
    let (e1, e2) = (b - a, c - a);
    let ju = (e1 * d2.y - e2 * d1.y) / det;
    let jv = (e2 * d1.x - e1 * d2.x) / det;
    2.0 * (ju.length_squared() + jv.length_squared()).sqrt()
}

/// The covered texels near the hit that a bilinear lookup at `uv` reads (wrapping, as the
/// renderer's does), with weights renormalised over them, and the share of the weight they
/// kept. With none among the four, the nearest such texel within two texels; else `None`.
fn footprint(raster: &UvRaster, uv: Vec2, near: &Near) -> Option<([Option<Tap>; 4], f32)> {
    let (w, h) = (raster.width as i64, raster.height as i64);
    let (fx, fy) = (uv.x * w as f32 - 0.5, uv.y * h as f32 - 0.5);
    if !(fx.is_finite() && fy.is_finite()) {
        return None;
    }
    let (x0, y0) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - x0, fy - y0);
    let at = |x: i64, y: i64| (y.rem_euclid(h) * w + x.rem_euclid(w)) as usize;
    let (x0, y0) = (x0 as i64, y0 as i64);
    let corners = [
        (at(x0, y0), (1.0 - tx) * (1.0 - ty)),
        (at(x0 + 1, y0), tx * (1.0 - ty)),
        (at(x0, y0 + 1), (1.0 - tx) * ty),
        (at(x0 + 1, y0 + 1), tx * ty),
    ];
    let usable = |i: usize, reach: f32| {
        raster.is_covered(i) && Vec3::from(raster.position[i]).distance(near.point) <= reach
    };
    // The four weights sum to 1, but their rounding may tip it over.
    let kept = corners.iter().filter(|(i, _)| usable(*i, near.reach)).map(|(_, wt)| wt).sum::<f32>().min(1.0);
    if kept > 0.0 {
        let taps = corners
            .map(|(i, wt)| usable(i, near.reach).then_some(Tap { texel: i as u32, weight: wt / kept }));
        return Some((taps, kept));
    }
    let (cx, cy) = (fx.round() as i64, fy.round() as i64);
    let nearest = (-2..=2i64)
        .flat_map(|dy| (-2..=2i64).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| usable(at(cx + dx, cy + dy), 2.0 * near.reach))
        .min_by_key(|&(dx, dy)| (dx * dx + dy * dy, dy, dx))?;
    let tap = Tap { texel: at(cx + nearest.0, cy + nearest.1) as u32, weight: 1.0 };
    Some(([Some(tap), None, None, None], 0.0))
}

/// How many bounces relighting takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bounces {
    /// Until the largest change is below [`CONVERGED`], at most [`MAX_BOUNCES`].
    Auto,
    /// Exactly this many; 0 is direct light only.
    Fixed(u32),
}

/// Bounces stop when no texel's radiance changes by more than this share.
pub const CONVERGED: f32 = 1e-3;

/// The most bounces [`Bounces::Auto`] takes.
pub const MAX_BOUNCES: u32 = 16;

/// A change is measured against the texel's own radiance, but at least this share of the mean:
/// a nearly black texel's relative change says nothing.
const DARK: f32 = 0.01;

/// Relit radiance with the light the mesh throws on itself.
#[derive(Clone, Debug)]
pub struct Bounced {
    /// The radiance per texel after the last bounce.
    pub radiance: Vec<Rgb<f32>>,
    /// E_ind/π per texel of the last bounce: `radiance` = direct + ρ · `indirect`.
    pub indirect: Vec<Rgb<f32>>,
    /// Bounces taken.
    pub bounces: u32,
    /// After each bounce, the largest change of a texel's radiance relative to it.
    pub residuals: Vec<f32>,
}

/// Iterates L_k+1 = direct + ρ · gather(L_k) from L_0 = direct: `albedo` and `direct` (the
/// radiance without interreflection, ρ·E_vis/π + Le) per texel, the raster's size.
pub fn bounce(transport: &Transport, albedo: &[Rgb<f32>], direct: &[Rgb<f32>], bounces: Bounces) -> Bounced {
    let limit = match bounces {
        Bounces::Auto => MAX_BOUNCES,
        Bounces::Fixed(n) => n,
    };
    let mut out = Bounced {
        radiance: direct.to_vec(),
        indirect: vec![[0.0; 3]; direct.len()],
        bounces: 0,
        residuals: Vec::new(),
    };
    while out.bounces < limit {
        let indirect = transport.gather(&out.radiance);
        let next: Vec<Rgb<f32>> = (0..direct.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| {
                let rho = albedo.get(i).copied().unwrap_or([0.0; 3]);
                [0, 1, 2].map(|c| direct[i][c] + rho[c] * indirect[i][c])
            })
            .collect();
        let residual = largest_change(&out.radiance, &next);
        (out.radiance, out.indirect) = (next, indirect);
        out.bounces += 1;
        out.residuals.push(residual);
        if bounces == Bounces::Auto && residual < CONVERGED {
            break;
        }
    }
    out
}

/// max over texels of |Δ lum| / max(lum, [`DARK`] · mean lum).
fn largest_change(before: &[Rgb<f32>], after: &[Rgb<f32>]) -> f32 {
    let lit: Vec<f32> = after.iter().map(|v| luminance(*v)).collect();
    let positive = lit.iter().filter(|v| **v > 0.0).count().max(1);
    let mean = lit.iter().map(|v| *v as f64).sum::<f64>() as f32 / positive as f32;
    let floor = (DARK * mean).max(f32::MIN_POSITIVE);
    (0..after.len()).map(|i| (lit[i] - luminance(before[i])).abs() / lit[i].max(floor)).fold(0.0, f32::max)
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};
    use relume_raster::{Mesh, RasterOptions, rasterize};

    use super::{Near, footprint};

    /// Where every texel is covered, a lookup keeps the whole of its bilinear weight and no
    /// more, whatever the rounding of the four weights' sum: more than 1 made the share read
    /// from filled texels, 1 − kept, negative (−8e-12 on one texel of a 1.28M-triangle grid),
    /// and the solve refuse the indirect light.
    #[test]
    fn a_lookup_on_covered_texels_keeps_all_its_weight_and_no_more() {
        let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let mesh = Mesh {
            positions: corners.iter().map(|[x, y]| Vec3::new(*x, 0.0, *y)).collect(),
            normals: vec![Vec3::Y; 4],
            uvs: corners.iter().map(|[u, v]| Vec2::new(*u, *v)).collect(),
            triangles: vec![[0, 2, 1], [0, 3, 2]],
            ..Mesh::default()
        };
        let raster = rasterize(&mesh, &RasterOptions::new(256, 256)).unwrap();
        let near = Near { point: Vec3::ZERO, reach: f32::INFINITY };
        let mut seed = 7u32;
        for _ in 0..100_000 {
            let mut next = || {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (seed >> 8) as f32 / (1 << 24) as f32
            };
            // Near a corner of the texture, where the four weights' rounding often tips the
            // sum over 1 (on 0.4% of lookups).
            let uv = Vec2::new(next(), next()) * 0.01;
            let (_, kept) = footprint(&raster, uv, &near).unwrap();
            assert!((0.999..=1.0).contains(&kept), "{uv}: kept {kept}");
        }
    }
}
