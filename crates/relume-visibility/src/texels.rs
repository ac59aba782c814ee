//! Per texel: how its visibility was decided, and the light E_blocked/π its own mesh takes from
//! it, so that E_vis = E(n) − E_blocked leaves today's evaluators the source of E(n).

use std::time::{Duration, Instant};

use glam::Vec3;
use relume_prefilter::Rgb;
use relume_probe::luminance;
use relume_probe::par::prelude::*;
use relume_raster::{Mesh, UvRaster};

use crate::{Lights, Occluders};

/// How a texel's visibility was decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// No triangle covers it.
    Empty,
    /// Nothing stands above its triangle's plane: no ray can be blocked.
    Open,
    /// Geometry stands above it, but so low that the light it could block is below the
    /// tolerance (the bound is recorded); treated as open.
    Horizon,
    /// Rays decided it.
    Traced,
}

/// How much visibility to compute.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Trace only the texels whose occluders could block more than `tolerance` of their light.
    Auto {
        /// A share of the texel's irradiance.
        tolerance: f32,
    },
    /// Trace every texel that has geometry above it.
    On,
    /// As [`Mode::On`], each texel with its own rays and none borrowed from its neighbours: the
    /// reference that reuse is measured against, and slower.
    Every,
}

/// The visibility of every texel of a raster.
#[derive(Clone, Debug)]
pub struct Visibility {
    /// Per texel, how it was decided.
    pub class: Vec<Class>,
    /// Per texel, the E/π its own mesh blocks: 0 where open, and where the shading normal is
    /// the face's, exactly.
    pub blocked: Vec<Rgb<f32>>,
    /// Per texel, the luminance of E/π before blocking, summed over the same samples; 0 where
    /// nothing was blocked.
    pub unblocked: Vec<f32>,
    /// Per mesh triangle, an upper bound on the sine of the elevation above its plane that
    /// any geometry reaches ([`Occluders::elevation_bound`]).
    pub face_bound: Vec<f32>,
    /// What it took.
    pub stats: Stats,
}

/// Counts and times of a visibility pass.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    /// Covered texels in each class: open, horizon, traced.
    pub open: usize,
    /// See [`Class::Horizon`].
    pub horizon: usize,
    /// See [`Class::Traced`].
    pub traced: usize,
    /// The largest share of a horizon texel's light that its occluders could block.
    pub horizon_bound: f32,
    /// Occlusion rays cast.
    pub rays: u64,
    /// Time spent bounding triangles and classifying texels, then tracing and reusing.
    pub classify_time: Duration,
    /// See [`Stats::classify_time`].
    pub trace_time: Duration,
}

/// A shading normal within this of the face's (1 − cos) cuts no wedge below the face plane:
/// flat-shaded meshes keep today's answer bit for bit.
const SAME_NORMAL: f32 = 1e-6;

/// Traced texels are decided coarse to fine: first on a grid of this stride, then at each
/// halving of it. A texel new at a level takes the bilinear mean of what the four masks of its
/// cell at the level above block of its own light when those four answers agree within
/// [`AGREE`] of its irradiance; else it casts its own rays. Near a shadow edge the answers
/// differ and every texel traces; inside smooth shade three in four borrow.
/// `reusing_agreeing_neighbours_changes_the_irradiance_by_a_fifth_of_a_percent` measures it.
pub const STRIDE: usize = 8;

/// How far the four corners' answers for a texel may spread, as a share of its irradiance.
const AGREE: f32 = 0.02;

/// What one texel needs: its point, shading normal and face normal, and its triangle's bound.
struct Texel {
    point: Vec3,
    n: Vec3,
    g: Vec3,
    /// The sine of the highest elevation above the face plane that geometry reaches.
    sin_top: f32,
}

/// One texel's answer before rays: its class (traced meaning "needs rays"), the light below
/// its face plane, and the rest of its light.
#[derive(Clone, Copy)]
struct Answer {
    class: Class,
    blocked: Rgb<f32>,
    unblocked: f32,
    bound: f32,
}

const EMPTY: Answer = Answer { class: Class::Empty, blocked: [0.0; 3], unblocked: 0.0, bound: 0.0 };

/// Which samples a traced point saw blocked (by the mesh, or below its face plane): one bit each.
type Mask = Vec<u64>;

/// The visibility of every covered texel of `raster` (rasterised from `mesh`) under `lights`.
///
/// # Panics
/// If `raster` was made without positions ([`relume_raster::Positions::Skip`]).
pub fn texel_visibility(
    occluders: &Occluders,
    mesh: &Mesh,
    raster: &UvRaster,
    lights: &Lights,
    mode: Mode,
) -> Visibility {
    let start = Instant::now();
    let tops: Vec<f32> = (0..mesh.triangles.len())
        .into_par_iter()
        .map(|f| occluders.elevation_bound(f as u32, mesh.triangles[f].map(|i| mesh.positions[i as usize])))
        .collect();
    let texel = |i: usize| {
        raster.triangle(i).map(|face| Texel {
            point: Vec3::from(raster.position[i]),
            n: Vec3::from(raster.normal[i]).normalize_or_zero(),
            g: occluders.normal(face),
            sin_top: tops[face as usize],
        })
    };
    let mut answers: Vec<Answer> = (0..raster.texels())
        .into_par_iter()
        .with_min_len(256)
        .map(|i| texel(i).map_or(EMPTY, |t| classify(lights, &t, mode)))
        .collect();
    let classified = start.elapsed();
    let mut stats = Stats::default();
    let every = mode == Mode::Every;
    let (decided, rays) = refine(occluders, lights, &answers, &texel, (raster.width, raster.height, every));
    for (i, blocked) in decided {
        for c in 0..3 {
            answers[i].blocked[c] += blocked[c];
        }
    }
    stats.rays = rays;
    for a in &mut answers {
        match a.class {
            Class::Open => stats.open += 1,
            Class::Horizon => stats.horizon += 1,
            Class::Traced => stats.traced += 1,
            Class::Empty => {}
        }
        stats.horizon_bound = stats.horizon_bound.max(a.bound);
        a.blocked = a.blocked.map(|b| b / std::f32::consts::PI);
    }
    stats.classify_time = classified;
    stats.trace_time = start.elapsed() - classified;
    let class = answers.iter().map(|a| a.class).collect();
    let blocked = answers.iter().map(|a| a.blocked).collect();
    let unblocked = answers.iter().map(|a| a.unblocked).collect();
    Visibility { class, blocked, unblocked, face_bound: tops, stats }
}

/// Masks that texels on the coarser grids lend to finer levels: `slot` per texel into `masks`.
struct Lent {
    slot: Vec<u32>,
    masks: Vec<Mask>,
}

impl Lent {
    fn get(&self, i: usize) -> Option<&Mask> {
        self.masks.get(*self.slot.get(i)? as usize)
    }
}

/// Decides every texel that needs rays, coarse to fine (see [`STRIDE`]): the light each loses
/// above its face plane, and the rays cast.
fn refine(
    occluders: &Occluders,
    lights: &Lights,
    answers: &[Answer],
    texel: &(dyn Fn(usize) -> Option<Texel> + Sync),
    (w, h, every): (usize, usize, bool),
) -> (Vec<(usize, Rgb<f32>)>, u64) {
    let mut lent = Lent { slot: vec![u32::MAX; answers.len()], masks: Vec::new() };
    let (mut decided, mut rays) = (Vec::new(), 0);
    let mut step = if every { 1 } else { STRIDE };
    let top = step;
    loop {
        let fresh: Vec<(usize, Rgb<f32>, Option<Mask>, u64)> = (0..answers.len())
            .into_par_iter()
            .with_min_len(64)
            .filter(|&i| {
                let (x, y) = (i % w, i / w);
                let on = x % step == 0 && y % step == 0;
                let coarser = step < top && x % (2 * step) == 0 && y % (2 * step) == 0;
                on && !coarser && answers[i].class == Class::Traced
            })
            .filter_map(|i| {
                let t = texel(i)?;
                let cell = (step < top).then(|| corners(&lent, (i % w, i / w), 2 * step, (w, h))).flatten();
                if let Some(masks) = cell
                    && let Some(blocked) =
                        interpolated(lights, &t, answers[i].unblocked, &masks, (i % w, i / w), 2 * step)
                {
                    // A borrower lends on its cell's first corner's mask.
                    return Some((i, blocked, (step > 1).then(|| masks[0].clone()), 0));
                }
                let (mask, cast) = trace(occluders, lights, &t);
                Some((i, apply(lights, &t, &mask), (step > 1).then_some(mask), cast))
            })
            .collect();
        for (i, blocked, mask, cast) in fresh {
            decided.push((i, blocked));
            rays += cast;
            if let Some(mask) = mask {
                lent.slot[i] = lent.masks.len() as u32;
                lent.masks.push(mask);
            }
        }
        if step == 1 {
            return (decided, rays);
        }
        step /= 2;
    }
}

/// The masks the four corners of the `size` cell around `(x, y)` lend, when all four lend one.
fn corners(lent: &Lent, (x, y): (usize, usize), size: usize, (w, h): (usize, usize)) -> Option<[&Mask; 4]> {
    let (x0, y0) = (x - x % size, y - y % size);
    let (x1, y1) = (x0 + size, y0 + size);
    if x1 >= w || y1 >= h {
        return None;
    }
    Some([lent.get(y0 * w + x0)?, lent.get(y0 * w + x1)?, lent.get(y1 * w + x0)?, lent.get(y1 * w + x1)?])
}

/// The light texel `t` at `(x, y)` loses, read bilinearly from the four corner masks of its
/// `size` cell, when their answers for it agree within [`AGREE`].
fn interpolated(
    lights: &Lights,
    t: &Texel,
    unblocked: f32,
    masks: &[&Mask; 4],
    (x, y): (usize, usize),
    size: usize,
) -> Option<Rgb<f32>> {
    let seen = masks.map(|m| apply(lights, t, m));
    let lum = seen.map(luminance);
    let spread = lum.iter().fold(f32::NEG_INFINITY, |m, v| m.max(*v))
        - lum.iter().fold(f32::INFINITY, |m, v| m.min(*v));
    if spread > AGREE * unblocked * std::f32::consts::PI {
        return None;
    }
    let (fx, fy) = ((x % size) as f32 / size as f32, (y % size) as f32 / size as f32);
    let weights = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
    Some([0, 1, 2].map(|c| (0..4).map(|k| weights[k] * seen[k][c]).sum()))
}

/// A texel's share of sample `k`: max(0, n·M_c) per channel.
fn share(lights: &Lights, n: Vec3, k: usize) -> Rgb<f32> {
    lights.moments[k].map(|m| n.dot(m).max(0.0))
}

/// One texel without rays: the wedge below its face plane, and whether its occluders, by their
/// bound, need rays.
fn classify(lights: &Lights, t: &Texel, mode: Mode) -> Answer {
    let mut a = Answer { class: Class::Open, ..EMPTY };
    if t.n == Vec3::ZERO || t.g == Vec3::ZERO {
        return a;
    }
    if t.n.dot(t.g) >= 1.0 - SAME_NORMAL && t.sin_top == 0.0 {
        return a;
    }
    // Light it could lose to occluders: above the face plane and below the highest geometry.
    let (mut reachable, mut total) = ([0.0f32; 3], [0.0f32; 3]);
    for k in 0..lights.len() {
        let e = share(lights, t.n, k);
        let up = t.g.dot(lights.directions[k]);
        for c in 0..3 {
            total[c] += e[c];
            if up <= 0.0 {
                a.blocked[c] += e[c];
            } else if up <= t.sin_top {
                reachable[c] += e[c];
            }
        }
    }
    a.unblocked = luminance(total) / std::f32::consts::PI;
    if t.sin_top == 0.0 {
        return a;
    }
    a.bound = luminance(reachable) / luminance(total).max(f32::MIN_POSITIVE);
    a.class = match mode {
        Mode::Auto { tolerance } if a.bound < tolerance => Class::Horizon,
        _ => Class::Traced,
    };
    if a.class == Class::Traced {
        a.bound = 0.0;
    }
    a
}

/// Rays from one texel toward every sample it could lose: the mask of those blocked, and the
/// rays cast. Directions below its face plane are blocked by convention, above its bound open.
fn trace(occluders: &Occluders, lights: &Lights, t: &Texel) -> (Mask, u64) {
    let mut mask = vec![0u64; lights.len().div_ceil(64)];
    let mut rays = 0;
    for (k, d) in lights.directions.iter().enumerate() {
        let up = t.g.dot(*d);
        let blocked = if up <= 0.0 {
            true
        } else if up > t.sin_top || share(lights, t.n, k) == [0.0; 3] {
            // Nothing to lose there; a neighbour reusing this mask checks its own share.
            false
        } else {
            rays += 1;
            !occluders.escapes(t.point, t.g, *d)
        };
        if blocked {
            mask[k / 64] |= 1 << (k % 64);
        }
    }
    (mask, rays)
}

/// The light a texel loses to the samples `mask` marks blocked above its own face plane (below
/// it, [`classify`] counted the wedge already).
fn apply(lights: &Lights, t: &Texel, mask: &Mask) -> Rgb<f32> {
    let mut blocked = [0.0f32; 3];
    for (word, bits) in mask.iter().enumerate() {
        let mut bits = *bits;
        while bits != 0 {
            let k = word * 64 + bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if t.g.dot(lights.directions[k]) <= 0.0 {
                continue;
            }
            let e = share(lights, t.n, k);
            for c in 0..3 {
                blocked[c] += e[c];
            }
        }
    }
    blocked
}
/// How much visibility changed the irradiance: E(n)/E_vis over covered texels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Correction {
    /// Mean, 95th percentile and maximum of the ratio (1 where nothing is blocked).
    pub mean: f64,
    /// See [`Correction::mean`].
    pub p95: f64,
    /// See [`Correction::mean`]; infinite where a texel lost all its light.
    pub max: f64,
    /// The share of covered texels that lose any light.
    pub shaded: f64,
    /// Shares of covered texels whose ratio passes 1.01 and 1.05.
    pub above_1_01: f64,
    /// See [`Correction::above_1_01`].
    pub above_1_05: f64,
}

impl Visibility {
    /// E(n)/E_vis per covered texel, by luminance, summarised.
    pub fn correction(&self) -> Correction {
        let mut ratios: Vec<f64> = (0..self.class.len())
            .filter(|&i| self.class[i] != Class::Empty)
            .map(|i| {
                let (all, lost) = (self.unblocked[i] as f64, luminance(self.blocked[i]) as f64);
                if lost <= 0.0 {
                    1.0
                } else if lost >= all {
                    f64::INFINITY
                } else {
                    all / (all - lost)
                }
            })
            .collect();
        if ratios.is_empty() {
            return Correction { mean: 1.0, p95: 1.0, max: 1.0, ..Correction::default() };
        }
        ratios.sort_by(f64::total_cmp);
        let n = ratios.len() as f64;
        let finite: Vec<f64> = ratios.iter().copied().filter(|r| r.is_finite()).collect();
        Correction {
            mean: finite.iter().sum::<f64>() / finite.len().max(1) as f64,
            p95: ratios[(ratios.len() * 95 / 100).min(ratios.len() - 1)],
            max: ratios[ratios.len() - 1],
            shaded: ratios.iter().filter(|r| **r > 1.0).count() as f64 / n,
            above_1_01: ratios.iter().filter(|r| **r > 1.01).count() as f64 / n,
            above_1_05: ratios.iter().filter(|r| **r > 1.05).count() as f64 / n,
        }
    }
}
