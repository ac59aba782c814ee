//! After the solve: invalid texels filled from valid ones, and gutters grown around islands.

use relume_probe::par::prelude::*;

use crate::solve::{Solution, TexelStatus};

/// What happens to covered texels that could not be solved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Fill {
    /// Push-pull interpolation from the valid texels (Gortler et al., "The Lumigraph", 1996).
    #[default]
    PushPull,
    /// Leave them black.
    Black,
}

/// One level of the push-pull pyramid: weighted values and their weights in [0, 1].
struct Level {
    w: usize,
    h: usize,
    value: Vec<[f32; 3]>,
    weight: Vec<f32>,
}

/// The next coarser level: each texel the weighted mean of its (up to four) children.
fn push(fine: &Level) -> Level {
    let (w, h) = (fine.w.div_ceil(2), fine.h.div_ceil(2));
    let (value, weight): (Vec<[f32; 3]>, Vec<f32>) = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let (mut sum, mut total) = ([0.0f32; 3], 0.0f32);
            for fy in 2 * y..(2 * y + 2).min(fine.h) {
                for fx in 2 * x..(2 * x + 2).min(fine.w) {
                    let j = fy * fine.w + fx;
                    let wt = fine.weight[j];
                    for c in 0..3 {
                        sum[c] += wt * fine.value[j][c];
                    }
                    total += wt;
                }
            }
            let v = if total > 0.0 { sum.map(|s| s / total) } else { [0.0; 3] };
            (v, total.min(1.0))
        })
        .unzip();
    Level { w, h, value, weight }
}

/// Bilinear lookup in a complete level at fine texel (x, y) of a level twice its size.
fn upsample(coarse: &Level, x: usize, y: usize) -> [f32; 3] {
    let fx = ((x as f32 + 0.5) * 0.5 - 0.5).clamp(0.0, (coarse.w - 1) as f32);
    let fy = ((y as f32 + 0.5) * 0.5 - 0.5).clamp(0.0, (coarse.h - 1) as f32);
    let (x0, y0) = (fx as usize, fy as usize);
    let (x1, y1) = ((x0 + 1).min(coarse.w - 1), (y0 + 1).min(coarse.h - 1));
    let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
    let at = |x: usize, y: usize| coarse.value[y * coarse.w + x];
    let mut out = [0.0f32; 3];
    for c in 0..3 {
        let top = at(x0, y0)[c] * (1.0 - tx) + at(x1, y0)[c] * tx;
        let bottom = at(x0, y1)[c] * (1.0 - tx) + at(x1, y1)[c] * tx;
        out[c] = top * (1.0 - ty) + bottom * ty;
    }
    out
}

/// Push-pull: values where `known`, a smooth interpolation of them everywhere else. Returns
/// `None` when nothing is known.
pub fn push_pull(values: &[[f32; 3]], known: &[bool], width: usize, height: usize) -> Option<Vec<[f32; 3]>> {
    if !known.iter().any(|k| *k) || values.len() != width * height || known.len() != width * height {
        return None;
    }
    let mut levels = vec![Level {
        w: width,
        h: height,
        value: values.to_vec(),
        weight: known.iter().map(|k| if *k { 1.0 } else { 0.0 }).collect(),
    }];
    while let Some(last) = levels.last().filter(|l| l.w > 1 || l.h > 1) {
        let next = push(last);
        levels.push(next);
    }
    // The coarsest level is one texel with weight 1; pulling down completes every level.
    for k in (0..levels.len() - 1).rev() {
        let (fine, coarse) = levels.split_at_mut(k + 1);
        let (fine, coarse) = (&mut fine[k], &coarse[0]);
        let w = fine.w;
        fine.value.par_iter_mut().zip(fine.weight.par_iter_mut()).enumerate().for_each(|(i, (v, wt))| {
            if *wt < 1.0 {
                let c = upsample(coarse, i % w, i / w);
                for ch in 0..3 {
                    v[ch] = *wt * v[ch] + (1.0 - *wt) * c[ch];
                }
                *wt = 1.0;
            }
        });
    }
    Some(levels.swap_remove(0).value)
}

/// Fills every covered texel that is not valid, as `fill` says; confidence stays 0 there.
/// With none to fill, the pyramid is not built.
pub fn fill(solution: &mut Solution, fill: Fill) {
    let needed = solution.status.par_iter().any(|s| !matches!(s, TexelStatus::Valid | TexelStatus::Empty));
    if fill == Fill::Black || !needed {
        solution.counts.filled = 0;
        return;
    }
    let (w, h) = (solution.albedo.width(), solution.albedo.height());
    let known: Vec<bool> = solution.status.iter().map(|s| *s == TexelStatus::Valid).collect();
    let Some(filled) = push_pull(solution.albedo.pixels(), &known, w, h) else { return };
    let mut count = 0;
    for ((dst, src), s) in solution.albedo.pixels_mut().iter_mut().zip(&filled).zip(&solution.status) {
        if !matches!(s, TexelStatus::Valid | TexelStatus::Empty) {
            *dst = *src;
            count += 1;
        }
    }
    solution.counts.filled = count;
}

/// Grows the albedo `passes` texels beyond the covered texels, so that filtering across UV
/// seams reads surface, not background.
pub fn dilate_gutter(solution: &mut Solution, passes: usize) {
    let (w, h) = (solution.albedo.width(), solution.albedo.height());
    let mut filled: Vec<bool> = solution.status.par_iter().map(|s| *s != TexelStatus::Empty).collect();
    let grown = relume_raster::dilate(
        solution.albedo.pixels_mut(),
        &mut filled,
        w,
        h,
        passes,
        relume_raster::dilate::mean_rgb,
    );
    solution.counts.gutter = grown.len();
}
