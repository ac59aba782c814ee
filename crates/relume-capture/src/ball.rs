//! Finding a mirror ball in a photo: its circle, to a fraction of a pixel. A Hough vote on a
//! reduced copy finds candidate circles; the best is then measured at full size, where the
//! photo's brightness changes fastest along rays from the centre, and fitted robustly, so
//! that the stand, a reflection or the room's own edges do not pull it.

use relume_probe::{Error, ErrorKind, HdrImage, Result, luminance};

/// A circle in pixel coordinates: the image's top-left corner is (0, 0), pixel centres are at
/// half-integers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    /// Centre, x.
    pub x: f64,
    /// Centre, y.
    pub y: f64,
    /// Radius.
    pub radius: f64,
}

impl Circle {
    /// The square around the circle, as `--ball-crop` takes it: left, top, width, height.
    pub fn square(&self) -> [f64; 4] {
        [self.x - self.radius, self.y - self.radius, 2.0 * self.radius, 2.0 * self.radius]
    }
}

/// A circle found, with how much of its rim the photo shows as an edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Found {
    /// The circle.
    pub circle: Circle,
    /// The share of the rim's directions where an edge lies on it (0 to 1).
    pub support: f64,
    /// Rim points the final fit kept.
    pub points: usize,
}

/// The reduced copy is at most this many pixels across.
const VOTE_SIZE: usize = 400;
/// A circle with edges along less of its rim than this is not a ball.
const MIN_SUPPORT: f64 = 0.45;
/// A second circle this close in support to the best makes the photo ambiguous.
const RIVAL: f64 = 0.8;
/// Angular bins of the support measure.
const BINS: usize = 90;

/// Finds the one mirror ball in `photo`. No circle, a circle that leaves the photo, or two
/// equally good circles are errors of kind [`ErrorKind::NotFound`].
pub fn find_ball(photo: &HdrImage, what: &str) -> Result<Found> {
    if photo.width() < 16 || photo.height() < 16 {
        return Err(Error::new(what, ErrorKind::NotFound, "the photo is too small to hold a ball"));
    }
    let tone = ToneImage::new(photo);
    let factor = photo.width().max(photo.height()).div_ceil(VOTE_SIZE);
    let small = tone.reduced(factor);
    let candidates = small.candidates();
    let best = *candidates.first().ok_or_else(|| no_ball(what))?;
    if best.support < MIN_SUPPORT {
        return Err(no_ball(what));
    }
    if let Some(rival) = candidates.iter().skip(1).find(|c| {
        let d = (c.circle.x - best.circle.x).hypot(c.circle.y - best.circle.y);
        d > 0.5 * best.circle.radius && c.support >= RIVAL * best.support
    }) {
        return Err(Error::new(
            what,
            ErrorKind::NotFound,
            format!(
                "two circles fit about as well: at ({:.0}, {:.0}) and ({:.0}, {:.0}) in the reduced copy",
                best.circle.x * factor as f64,
                best.circle.y * factor as f64,
                rival.circle.x * factor as f64,
                rival.circle.y * factor as f64
            ),
        ));
    }
    let f = factor as f64;
    let coarse = Circle { x: best.circle.x * f, y: best.circle.y * f, radius: best.circle.radius * f };
    // Each pass narrows the search about the last circle, so that edges inside the ball or on
    // the wall beside it fall out of reach.
    let mut fitted = (coarse, 0);
    for reach in [4.0 * f + 4.0, 4.0, 2.0] {
        fitted = tone.refine(fitted.0, reach).ok_or_else(|| no_ball(what))?;
    }
    let (circle, points) = fitted;
    let inside = circle.x - circle.radius >= -0.5
        && circle.y - circle.radius >= -0.5
        && circle.x + circle.radius <= photo.width() as f64 + 0.5
        && circle.y + circle.radius <= photo.height() as f64 + 0.5;
    if !inside {
        return Err(Error::new(what, ErrorKind::NotFound, "the ball's circle runs past the photo's edge"));
    }
    Ok(Found { circle, support: best.support, points })
}

fn no_ball(what: &str) -> Error {
    Error::new(what, ErrorKind::NotFound, "no circle with a clear edge: the photo shows no mirror ball")
}

/// Luminance compressed around the photo's median, so that a bright ball and a dim room both
/// keep their edges.
struct ToneImage {
    width: usize,
    height: usize,
    values: Vec<f32>,
}

impl ToneImage {
    fn new(photo: &HdrImage) -> ToneImage {
        let lum: Vec<f32> = photo.pixels().iter().map(|p| luminance(*p).max(0.0)).collect();
        let mut sample: Vec<f32> = lum.iter().step_by((lum.len() / 4096).max(1)).copied().collect();
        sample.sort_by(f32::total_cmp);
        let median = sample[sample.len() / 2].max(1e-6);
        let values = lum.iter().map(|l| l / (l + median)).collect();
        ToneImage { width: photo.width(), height: photo.height(), values }
    }

    fn at(&self, x: usize, y: usize) -> f32 {
        self.values[y * self.width + x]
    }

    /// Bilinear, at pixel coordinates (centres at half-integers), clamped to the edge.
    fn sample(&self, px: f64, py: f64) -> f32 {
        let fx = (px - 0.5).clamp(0.0, (self.width - 1) as f64);
        let fy = (py - 0.5).clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (wx, wy) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
        let top = self.at(x0, y0) * (1.0 - wx) + self.at(x1, y0) * wx;
        let bottom = self.at(x0, y1) * (1.0 - wx) + self.at(x1, y1) * wx;
        top * (1.0 - wy) + bottom * wy
    }

    /// The image averaged over `factor`×`factor` blocks.
    fn reduced(&self, factor: usize) -> ToneImage {
        let (w, h) = (self.width / factor, self.height / factor);
        let mut values = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0;
                for dy in 0..factor {
                    for dx in 0..factor {
                        s += self.at(x * factor + dx, y * factor + dy);
                    }
                }
                values[y * w + x] = s / (factor * factor) as f32;
            }
        }
        ToneImage { width: w, height: h, values }
    }

    /// Sobel gradients of the pixels with the strongest tenth of them: position, unit
    /// gradient.
    fn edges(&self) -> Vec<([f64; 2], [f64; 2])> {
        let (w, h) = (self.width, self.height);
        let mut grads = Vec::new();
        for y in 1..h - 1 {
            for x in 1..w - 1 {
                let v = |dx: usize, dy: usize| self.at(x + dx - 1, y + dy - 1);
                let gx = (v(2, 0) + 2.0 * v(2, 1) + v(2, 2)) - (v(0, 0) + 2.0 * v(0, 1) + v(0, 2));
                let gy = (v(0, 2) + 2.0 * v(1, 2) + v(2, 2)) - (v(0, 0) + 2.0 * v(1, 0) + v(2, 0));
                grads.push((x, y, gx, gy, gx.hypot(gy)));
            }
        }
        let mut mags: Vec<f32> = grads.iter().map(|g| g.4).collect();
        mags.sort_by(f32::total_cmp);
        let cut = mags[mags.len() * 9 / 10].max(0.02);
        grads
            .into_iter()
            .filter(|g| g.4 >= cut)
            .map(|(x, y, gx, gy, m)| {
                ([x as f64 + 0.5, y as f64 + 0.5], [f64::from(gx / m), f64::from(gy / m)])
            })
            .collect()
    }

    /// Circles the edges vote for, best supported first: centres by votes along each edge's
    /// gradient, then each centre's radius by how much of the rim it explains.
    fn candidates(&self) -> Vec<Found> {
        let (w, h) = (self.width, self.height);
        let short = w.min(h) as f64;
        let (rmin, rmax) = ((0.04 * short).max(4.0), 0.5 * short);
        let edges = self.edges();
        let mut votes = vec![0u32; w * h];
        for (p, g) in &edges {
            let mut r = rmin;
            while r <= rmax {
                for s in [-1.0, 1.0] {
                    let (cx, cy) = (p[0] + s * r * g[0], p[1] + s * r * g[1]);
                    if cx >= 0.0 && cy >= 0.0 && (cx as usize) < w && (cy as usize) < h {
                        votes[cy as usize * w + cx as usize] += 1;
                    }
                }
                r += 1.0;
            }
        }
        let peaks = peaks(&votes, w, h, rmin as usize);
        let mut found: Vec<Found> = peaks
            .into_iter()
            .map(|(x, y)| radius_at(&edges, [x as f64 + 0.5, y as f64 + 0.5], (rmin, rmax)))
            .collect();
        found.sort_by(|a, b| b.support.total_cmp(&a.support));
        found
    }

    /// The circle measured at full size: along rays from the centre, where the image changes
    /// fastest within `reach` of the rim, then a circle fitted to those points with outliers
    /// dropped.
    fn refine(&self, c: Circle, reach: f64) -> Option<(Circle, usize)> {
        const RAYS: usize = 720;
        const STEP: f64 = 0.25;
        let mut points = Vec::with_capacity(RAYS);
        for k in 0..RAYS {
            let a = std::f64::consts::TAU * k as f64 / RAYS as f64;
            let (dx, dy) = (a.cos(), a.sin());
            let n = (2.0 * reach / STEP) as usize + 1;
            let profile: Vec<f32> = (0..n)
                .map(|i| {
                    let t = c.radius - reach + i as f64 * STEP;
                    self.sample(c.x + t * dx, c.y + t * dy)
                })
                .collect();
            if let Some((t, strength)) = steepest(&profile, STEP) {
                let t = c.radius - reach + t;
                points.push(([c.x + t * dx, c.y + t * dy], strength));
            }
        }
        let mut strengths: Vec<f64> = points.iter().map(|p| p.1).collect();
        strengths.sort_by(f64::total_cmp);
        let floor = 0.25 * strengths.get(strengths.len() / 2).copied().unwrap_or(0.0);
        let kept: Vec<[f64; 2]> = points.iter().filter(|p| p.1 > floor).map(|p| p.0).collect();
        fit_robust(&kept)
    }
}

/// Local maxima of the smoothed votes, at least `spacing` apart, strongest first (at most 8).
fn peaks(votes: &[u32], w: usize, h: usize, spacing: usize) -> Vec<(usize, usize)> {
    let smooth = |x: usize, y: usize| -> u32 {
        let mut s = 0;
        for yy in y.saturating_sub(1)..(y + 2).min(h) {
            for xx in x.saturating_sub(1)..(x + 2).min(w) {
                s += votes[yy * w + xx];
            }
        }
        s
    };
    let mut all: Vec<(u32, usize, usize)> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .filter(|&(x, y)| votes[y * w + x] > 0)
        .map(|(x, y)| (smooth(x, y), x, y))
        .collect();
    all.sort_by(|a, b| b.0.cmp(&a.0).then(a.2.cmp(&b.2)).then(a.1.cmp(&b.1)));
    let mut out: Vec<(usize, usize)> = Vec::new();
    for (_, x, y) in all {
        let far = out.iter().all(|&(px, py)| px.abs_diff(x).max(py.abs_diff(y)) > spacing);
        if far {
            out.push((x, y));
            if out.len() == 8 {
                break;
            }
        }
    }
    out
}

/// The radius about `centre` that the most rim directions support: edges whose gradient
/// points along the ray from the centre, binned by distance and by angle.
fn radius_at(edges: &[([f64; 2], [f64; 2])], centre: [f64; 2], (rmin, rmax): (f64, f64)) -> Found {
    let bins = rmax.ceil() as usize + 2;
    let mut masks = vec![0u128; bins];
    for (p, g) in edges {
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        let d = dx.hypot(dy);
        if d < rmin - 1.0 || d > rmax + 1.0 || d == 0.0 {
            continue;
        }
        if ((g[0] * dx + g[1] * dy) / d).abs() < 0.9 {
            continue;
        }
        let angle = dy.atan2(dx).rem_euclid(std::f64::consts::TAU);
        let bin = ((angle / std::f64::consts::TAU * BINS as f64) as usize).min(BINS - 1);
        masks[(d.round() as usize).min(bins - 1)] |= 1u128 << bin;
    }
    let mut best = (0u32, rmin);
    for r in (rmin.ceil() as usize).max(1)..bins - 1 {
        let covered = (masks[r - 1] | masks[r] | masks[r + 1]).count_ones();
        if covered > best.0 {
            best = (covered, r as f64);
        }
    }
    let circle = Circle { x: centre[0], y: centre[1], radius: best.1 };
    Found { circle, support: f64::from(best.0) / BINS as f64, points: 0 }
}

/// Where a profile's slope is steepest, to a fraction of a step (a parabola through the peak
/// and its neighbours), and how steep; `None` on a flat profile.
fn steepest(profile: &[f32], step: f64) -> Option<(f64, f64)> {
    if profile.len() < 5 {
        return None;
    }
    // Central differences two samples apart smooth the bilinear kinks.
    let slope: Vec<f64> = (2..profile.len() - 2)
        .map(|i| f64::from((profile[i + 2] - profile[i - 2]).abs()) / (4.0 * step))
        .collect();
    let (k, &top) = slope.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if top <= 0.0 || k == 0 || k + 1 == slope.len() {
        return None;
    }
    let (l, r) = (slope[k - 1], slope[k + 1]);
    let denom = l - 2.0 * top + r;
    let offset = if denom < 0.0 { (0.5 * (l - r) / denom).clamp(-0.5, 0.5) } else { 0.0 };
    Some(((k as f64 + 2.0 + offset) * step, top))
}

/// A least-squares circle (Kåsa's algebraic fit), refitted three times without the points
/// more than three robust deviations off it.
fn fit_robust(points: &[[f64; 2]]) -> Option<(Circle, usize)> {
    let mut kept: Vec<[f64; 2]> = points.to_vec();
    let mut circle = fit_circle(&kept)?;
    for _ in 0..4 {
        let residuals: Vec<f64> =
            kept.iter().map(|p| ((p[0] - circle.x).hypot(p[1] - circle.y) - circle.radius).abs()).collect();
        let mut sorted = residuals.clone();
        sorted.sort_by(f64::total_cmp);
        let mad = sorted[sorted.len() / 2];
        let cut = (3.0 * 1.4826 * mad).max(0.2);
        kept = kept.iter().zip(&residuals).filter(|(_, r)| **r <= cut).map(|(p, _)| *p).collect();
        circle = fit_circle(&kept)?;
    }
    Some((circle, kept.len()))
}

/// The circle x² + y² + Dx + Ey + F = 0 nearest the points in the algebraic sense, solved
/// about their mean for conditioning; `None` for fewer than 8 points or a degenerate set.
fn fit_circle(points: &[[f64; 2]]) -> Option<Circle> {
    if points.len() < 8 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
    let (mut suu, mut svv, mut suv, mut suuu, mut svvv, mut suvv, mut svuu) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for p in points {
        let (u, v) = (p[0] - mx, p[1] - my);
        suu += u * u;
        svv += v * v;
        suv += u * v;
        suuu += u * u * u;
        svvv += v * v * v;
        suvv += u * v * v;
        svuu += v * u * u;
    }
    // The centre (uc, vc) solves [suu suv; suv svv] c = ½ [suuu + suvv; svvv + svuu].
    let det = suu * svv - suv * suv;
    if det.abs() < 1e-12 {
        return None;
    }
    let (b1, b2) = (0.5 * (suuu + suvv), 0.5 * (svvv + svuu));
    let uc = (b1 * svv - b2 * suv) / det;
    let vc = (suu * b2 - suv * b1) / det;
    let radius = (uc * uc + vc * vc + (suu + svv) / n).sqrt();
    Some(Circle { x: uc + mx, y: vc + my, radius })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_points_on_an_arc_with_outliers() {
        let truth = Circle { x: 40.3, y: -12.7, radius: 25.9 };
        let mut points: Vec<[f64; 2]> = (0..200)
            .map(|k| {
                let a = 5.0 * k as f64 / 200.0;
                [truth.x + truth.radius * a.cos(), truth.y + truth.radius * a.sin()]
            })
            .collect();
        points.extend([[0.0, 0.0], [40.0, -12.0], [70.0, 3.0]]);
        let (c, kept) = fit_robust(&points).unwrap();
        assert!((c.x - truth.x).abs() < 1e-6 && (c.y - truth.y).abs() < 1e-6, "{c:?}");
        assert!((c.radius - truth.radius).abs() < 1e-6 && kept == 200);
    }
}
