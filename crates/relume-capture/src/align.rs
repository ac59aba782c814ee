//! Ward's (2003) median threshold bitmaps: the translation between two exposures of one scene,
//! found on an image pyramid. Thresholding each photo at its own median makes the bitmaps
//! alike whatever the exposure; pixels near the median are left out, as noise flips them.

use relume_probe::par::prelude::*;

/// Grey levels within this of the median are left out of the comparison (Ward's 4).
const EXCLUSION: u8 = 4;
/// The eight shifts around the centre.
const NEIGHBOURS: [(i32, i32); 8] = [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)];
/// The coarsest level stays at least this many pixels on its short side.
const SMALLEST: usize = 16;

/// One photo's bitmaps at every level, finest first. Each byte holds bit 0 (above the median)
/// and bit 1 (far enough from the median to count).
#[derive(Clone, Debug)]
pub struct Bitmaps {
    levels: Vec<Level>,
}

#[derive(Clone, Debug)]
struct Level {
    width: usize,
    height: usize,
    bits: Vec<u8>,
}

impl Bitmaps {
    /// The pyramid of a grey image, with at most `levels` levels (the largest shift found is
    /// 2^levels − 1 pixels).
    pub fn new(grey: &[u8], width: usize, height: usize, levels: usize) -> Bitmaps {
        let mut out = vec![threshold(grey, width, height)];
        let mut current = (Vec::new(), width, height);
        while out.len() < levels.max(1) && current.1.min(current.2) / 2 >= SMALLEST {
            let source: &[u8] = if out.len() == 1 { grey } else { &current.0 };
            current = halve(source, current.1, current.2);
            out.push(threshold(&current.0, current.1, current.2));
        }
        Bitmaps { levels: out }
    }

    /// Levels in the pyramid.
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// How far `other` is moved from `self`: the shift `(dx, dy)` such that pixel `(x, y)` of
    /// `self` shows what pixel `(x + dx, y + dy)` of `other` shows.
    pub fn shift_of(&self, other: &Bitmaps) -> (i32, i32) {
        let levels = self.levels.len().min(other.levels.len());
        let mut shift = (0i32, 0i32);
        for l in (0..levels).rev() {
            let (a, b) = (&self.levels[l], &other.levels[l]);
            let base = (shift.0 * 2, shift.1 * 2);
            // The centre first, and a neighbour only where it is strictly better: bitmaps with
            // nothing to compare (an exposure clipped nearly everywhere) leave the shift alone.
            let mut best = (mismatch(a, b, base), base);
            for (dx, dy) in NEIGHBOURS {
                let s = (base.0 + dx, base.1 + dy);
                let e = mismatch(a, b, s);
                if e < best.0 {
                    best = (e, s);
                }
            }
            shift = best.1;
        }
        shift
    }
}

/// The bitmaps of one level: above the median, and away from it.
fn threshold(grey: &[u8], width: usize, height: usize) -> Level {
    // Per-chunk histograms, summed: integer counts, the same at any thread count.
    let histogram = grey
        .par_chunks(1 << 16)
        .map(|chunk| {
            let mut h = [0usize; 256];
            for &g in chunk {
                h[g as usize] += 1;
            }
            h
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold([0usize; 256], |mut a, h| {
            for (x, y) in a.iter_mut().zip(h) {
                *x += y;
            }
            a
        });
    let half = grey.len() / 2;
    let mut seen = 0;
    let median = histogram
        .iter()
        .position(|&n| {
            seen += n;
            seen > half
        })
        .unwrap_or(128) as u8;
    let bits = grey
        .par_iter()
        .map(|&g| u8::from(g > median) | (u8::from(g.abs_diff(median) > EXCLUSION) << 1))
        .collect();
    Level { width, height, bits }
}

/// The image at half size, each pixel the mean of four.
fn halve(grey: &[u8], width: usize, height: usize) -> (Vec<u8>, usize, usize) {
    let (w, h) = (width / 2, height / 2);
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let (r0, r1) = (&grey[2 * y * width..], &grey[(2 * y + 1) * width..]);
        for (x, o) in row.iter_mut().enumerate() {
            let s = u32::from(r0[2 * x])
                + u32::from(r0[2 * x + 1])
                + u32::from(r1[2 * x])
                + u32::from(r1[2 * x + 1]);
            *o = ((s + 2) / 4) as u8;
        }
    });
    (out, w, h)
}

/// The share of the overlap where the two bitmaps disagree, both pixels counting.
fn mismatch(a: &Level, b: &Level, (dx, dy): (i32, i32)) -> f64 {
    let (w, h) = (a.width.min(b.width) as i64, a.height.min(b.height) as i64);
    let (dx, dy) = (dx as i64, dy as i64);
    let (x0, x1) = ((-dx).max(0), (w - dx).min(w));
    let (y0, y1) = ((-dy).max(0), (h - dy).min(h));
    if x1 <= x0 || y1 <= y0 {
        return f64::INFINITY;
    }
    let count: u64 = (y0..y1)
        .into_par_iter()
        .map(|y| {
            let ra = &a.bits[(y * a.width as i64) as usize..][x0 as usize..x1 as usize];
            let start = ((y + dy) * b.width as i64 + x0 + dx) as usize;
            let rb = &b.bits[start..start + (x1 - x0) as usize];
            // Bit 1 survives where the thresholds differ and both pixels count.
            ra.iter().zip(rb).map(|(&p, &q)| u64::from((((p ^ q) << 1) & p & q) >> 1)).sum::<u64>()
        })
        .sum();
    count as f64 / ((x1 - x0) * (y1 - y0)) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured grey image, shifted: pixel (x, y) shows the scene at (x + sx, y + sy).
    fn scene(w: usize, h: usize, (sx, sy): (i32, i32), gain: f32) -> Vec<u8> {
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f32 + sx as f32, (i / w) as f32 + sy as f32);
                // Broad shapes and fine detail, as a photo has.
                let detail = ((x * 0.9).sin() * (y * 1.3).cos()) * 0.08;
                let v = 0.5
                    + 0.25 * (x * 0.13).sin() * (y * 0.07).cos()
                    + 0.15 * ((x * 0.031 + y * 0.047).sin())
                    + detail;
                (255.0 * (v * gain).clamp(0.0, 1.0)) as u8
            })
            .collect()
    }

    #[test]
    fn finds_the_shift_between_two_exposures() {
        let (w, h) = (200, 150);
        for shift in [(0, 0), (3, -2), (-7, 5), (12, 9)] {
            let a = Bitmaps::new(&scene(w, h, (0, 0), 1.0), w, h, 5);
            let b = Bitmaps::new(&scene(w, h, shift, 0.6), w, h, 5);
            assert_eq!(a.shift_of(&b), (-shift.0, -shift.1), "shift {shift:?}");
        }
    }

    #[test]
    fn an_exposure_clipped_nearly_everywhere_is_left_where_it_is() {
        let (w, h) = (200, 150);
        let a = Bitmaps::new(&scene(w, h, (0, 0), 1.0), w, h, 5);
        let white = Bitmaps::new(&scene(w, h, (0, 0), 40.0), w, h, 5);
        assert_eq!(a.shift_of(&white), (0, 0));
    }
}
