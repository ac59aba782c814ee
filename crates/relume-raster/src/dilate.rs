//! Gutter dilation: data grown outward from filled texels into empty ones, so that filtering
//! and mip-mapping across UV seams never read background.

use relume_probe::par::prelude::*;

/// Rows of the grid that one task covers when a pass's values are put in place and the next
/// frontier is found.
const BAND_ROWS: usize = 32;

/// The neighbours of texel `i` in a `w × h` grid, clipped to it, in index order: up to 8, and
/// how many.
#[inline]
fn neighbours(i: usize, w: usize, h: usize) -> ([usize; 8], usize) {
    let (x, y) = (i % w, i / w);
    let (mut around, mut count) = ([0; 8], 0);
    for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
        for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
            if (nx, ny) != (x, y) {
                around[count] = ny * w + nx;
                count += 1;
            }
        }
    }
    (around, count)
}

/// Grows `values` outward by `passes` texels. Each pass fills every empty texel that touches a
/// filled one with `combine` of those neighbours (up to 8, in row-major order), and marks it
/// in `filled`. Only the frontier is visited, so the cost follows the gutter, not the texture.
/// Returns the texels it filled, pass by pass, each pass in index order. Mismatched lengths
/// fill nothing.
pub fn dilate<T: Copy + Send + Sync>(
    values: &mut [T],
    filled: &mut [bool],
    width: usize,
    height: usize,
    passes: usize,
    combine: impl Fn(&[T]) -> T + Sync,
) -> Vec<usize> {
    let (w, h) = (width, height);
    let n = w.saturating_mul(h);
    if passes == 0 || n == 0 || values.len() != n || filled.len() != n {
        return Vec::new();
    }
    let mut frontier = first_frontier(filled, w, h);
    let mut grown = Vec::new();
    for _ in 0..passes {
        if frontier.is_empty() {
            break;
        }
        // Each pass reads only the state before it, so the frontier's texels are independent.
        let updates: Vec<T> = {
            let (values, filled) = (&*values, &*filled);
            frontier
                .par_iter()
                .map(|&i| {
                    // Up to 8 neighbours on the stack: no allocation per frontier texel.
                    let mut around = [values[i]; 8];
                    let (near, count) = neighbours(i, w, h);
                    let mut known = 0;
                    for &j in near[..count].iter().filter(|&&j| filled[j]) {
                        around[known] = values[j];
                        known += 1;
                    }
                    combine(&around[..known])
                })
                .collect()
        };
        place(values, filled, w, &frontier, &updates);
        let next = beside(filled, w, h, &frontier);
        grown.append(&mut frontier);
        frontier = next;
    }
    grown
}

/// Empty texels beside filled ones, in index order. Per row: OR the three rows around it, then
/// spread that a texel sideways; each step a loop over bools the compiler vectorises, and runs
/// of texels with no empty texel near a filled one are skipped a chunk at a time.
fn first_frontier(filled: &[bool], w: usize, h: usize) -> Vec<usize> {
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let row = &filled[y * w..(y + 1) * w];
            let mut column = row.to_vec();
            for ny in [y.wrapping_sub(1), y + 1].into_iter().filter(|&ny| ny < h) {
                for (c, f) in column.iter_mut().zip(&filled[ny * w..(ny + 1) * w]) {
                    *c |= *f;
                }
            }
            let mut near = column.clone();
            for (n, c) in near[1..].iter_mut().zip(&column) {
                *n |= *c;
            }
            for (n, c) in near.iter_mut().zip(&column[1..]) {
                *n |= *c;
            }
            let mut found = Vec::new();
            for (k, (near, row)) in near.chunks(64).zip(row.chunks(64)).enumerate() {
                if near.iter().zip(row).fold(false, |any, (n, f)| any | (*n & !*f)) {
                    let at = near.iter().zip(row).enumerate().filter(|(_, (n, f))| **n && !**f);
                    found.extend(at.map(|(x, _)| y * w + k * 64 + x));
                }
            }
            found
        })
        .collect()
}

/// The empty texels beside the sorted texels `at`, once each, in index order: a band of rows
/// per task, each finding its own from the texels in and next to it.
fn beside(filled: &[bool], w: usize, h: usize, at: &[usize]) -> Vec<usize> {
    (0..h.div_ceil(BAND_ROWS))
        .into_par_iter()
        .flat_map_iter(|b| {
            let band = b * BAND_ROWS * w..((b + 1) * BAND_ROWS).min(h) * w;
            let from = at.partition_point(|&i| i + w < band.start);
            let to = at.partition_point(|&i| i < band.end + w);
            let mut found: Vec<usize> = at[from..to]
                .iter()
                .flat_map(|&i| {
                    let (near, count) = neighbours(i, w, h);
                    (0..count).map(move |k| near[k])
                })
                .filter(|j| band.contains(j) && !filled[*j])
                .collect();
            found.sort_unstable();
            found.dedup();
            found
        })
        .collect()
}

/// Writes `updates` at the sorted texels `at`, a band of rows per task.
fn place<T: Copy + Send + Sync>(
    values: &mut [T],
    filled: &mut [bool],
    w: usize,
    at: &[usize],
    updates: &[T],
) {
    let band = BAND_ROWS * w;
    values.par_chunks_mut(band).zip(filled.par_chunks_mut(band)).enumerate().for_each(
        |(b, (values, filled))| {
            let start = b * band;
            let from = at.partition_point(|&i| i < start);
            let to = at.partition_point(|&i| i < start + values.len());
            for (&i, v) in at[from..to].iter().zip(&updates[from..to]) {
                values[i - start] = *v;
                filled[i - start] = true;
            }
        },
    );
}

/// The mean of RGB values, for [`dilate`].
pub fn mean_rgb(values: &[[f32; 3]]) -> [f32; 3] {
    let mut sum = [0.0f32; 3];
    for v in values {
        for c in 0..3 {
            sum[c] += v[c];
        }
    }
    let n = values.len().max(1) as f32;
    sum.map(|s| s / n)
}
