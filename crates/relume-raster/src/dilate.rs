//! Gutter dilation: data grown outward from filled texels into empty ones, so that filtering
//! and mip-mapping across UV seams never read background.

use relume_probe::par::prelude::*;

/// The 8 neighbours of texel `i` in a `w × h` grid, clipped to it.
fn neighbours(i: usize, w: usize, h: usize, f: &mut dyn FnMut(usize)) {
    let (x, y) = (i % w, i / w);
    for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
        for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
            if (nx, ny) != (x, y) {
                f(ny * w + nx);
            }
        }
    }
}

/// Grows `values` outward by `passes` texels. Each pass fills every empty texel that touches a
/// filled one with `combine` of those neighbours (up to 8, in row-major order), and marks it
/// in `filled`. Only the frontier is visited, so the cost follows the gutter, not the texture.
/// Returns the texels it filled, pass by pass. Mismatched lengths fill nothing.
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
    // Empty texels beside filled ones, in index order: per row, OR the three rows around it,
    // then the three columns, in tight loops over bools.
    let mut frontier: Vec<usize> = {
        let filled = &*filled;
        (0..h)
            .into_par_iter()
            .flat_map_iter(|y| {
                let mut column = vec![false; w];
                for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                    for (c, f) in column.iter_mut().zip(&filled[ny * w..(ny + 1) * w]) {
                        *c |= *f;
                    }
                }
                (0..w).filter_map(move |x| {
                    let near = column[x.saturating_sub(1)] | column[x] | column[(x + 1).min(w - 1)];
                    (near && !filled[y * w + x]).then_some(y * w + x)
                })
            })
            .collect()
    };
    let mut queued = vec![false; n];
    for &i in &frontier {
        queued[i] = true;
    }
    let mut grown = Vec::new();
    for _ in 0..passes {
        if frontier.is_empty() {
            break;
        }
        let updates: Vec<(usize, T)> = {
            let (values, filled) = (&*values, &*filled);
            frontier
                .par_iter()
                .map(|&i| {
                    // Up to 8 neighbours on the stack: no allocation per frontier texel.
                    let mut around = [values[i]; 8];
                    let mut count = 0;
                    neighbours(i, w, h, &mut |j| {
                        if filled[j] {
                            around[count] = values[j];
                            count += 1;
                        }
                    });
                    (i, combine(&around[..count]))
                })
                .collect()
        };
        for &(i, v) in &updates {
            values[i] = v;
            filled[i] = true;
            grown.push(i);
        }
        // Each pass reads only the state before it, so the frontier's order does not matter.
        let mut next = Vec::new();
        for &(i, _) in &updates {
            neighbours(i, w, h, &mut |j| {
                if !filled[j] && !queued[j] {
                    queued[j] = true;
                    next.push(j);
                }
            });
        }
        frontier = next;
    }
    grown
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
