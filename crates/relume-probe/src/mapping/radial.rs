//! The radial maps: the mirror ball (the paper's sphere map) and Debevec's angular map. Both put
//! the disc of directions in the image's inscribed circle, +Z at the centre and −Z at the rim.

use std::f64::consts::PI;

use glam::Vec3;

use super::{atan2, floor};
use crate::direction::Direction;
use crate::image::HdrImage;

/// A mirror ball or angular map at one size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Radial {
    /// Mirror ball (else angular).
    pub(crate) ball: bool,
    pub(crate) width: usize,
    pub(crate) height: usize,
    /// 2/W and 2/H, for the disc coordinates.
    two_over: (f32, f32),
}

impl Radial {
    pub(crate) fn new(ball: bool, width: usize, height: usize) -> Radial {
        Radial { ball, width, height, two_over: (2.0 / width as f32, 2.0 / height as f32) }
    }

    /// Disc coordinates `(a, b)` of an image point.
    fn disc(&self, px: f32, py: f32) -> (f32, f32) {
        (px * self.two_over.0 - 1.0, 1.0 - py * self.two_over.1)
    }

    pub(crate) fn direction_and_density(&self, px: f32, py: f32) -> Option<(Direction, f32)> {
        let (w, h) = (self.width as f32, self.height as f32);
        let (a, b) = self.disc(px, py);
        if self.ball {
            let r2 = a * a + b * b;
            if r2 > 1.0 {
                return None;
            }
            let c = (1.0 - r2).sqrt();
            // r = 2(n·v)n − v with v = +Z; the ball is equal-area: dΩ = 4 da db.
            let d = Direction::from_unit(Vec3::new(2.0 * c * a, 2.0 * c * b, 2.0 * c * c - 1.0));
            return Some((d, 16.0 / (w * h)));
        }
        let r = (a * a + b * b).sqrt();
        if r > 1.0 {
            return None;
        }
        let (st, ct) = (std::f32::consts::PI * r).sin_cos();
        // sin(πr)/r stays finite at the centre.
        let k = if r > 1e-6 { st / r } else { std::f32::consts::PI };
        let d = Direction::new(Vec3::new(k * a, k * b, ct))?;
        Some((d, std::f32::consts::PI * k * 4.0 / (w * h)))
    }

    pub(crate) fn point_of(&self, v: Vec3) -> (f32, f32) {
        let (a, b) = if self.ball {
            // The ball normal halves the angle between the view (+Z) and d.
            match Direction::new(v + Vec3::Z) {
                Some(n) => (n.x(), n.y()),
                None => (1.0, 0.0),
            }
        } else {
            let q = (v.x * v.x + v.y * v.y).sqrt();
            let r = atan2(q, v.z) / std::f32::consts::PI;
            if q > 1e-12 { (r * v.x / q, r * v.y / q) } else { (0.0, 0.0) }
        };
        ((a + 1.0) * 0.5 * self.width as f32, (1.0 - b) * 0.5 * self.height as f32)
    }

    pub(crate) fn is_valid(&self, x: usize, y: usize) -> bool {
        let (a, b) = self.disc(x as f32 + 0.5, y as f32 + 0.5);
        a * a + b * b <= 1.0
    }

    pub(crate) fn density_toward(&self, v: Vec3) -> f32 {
        let (w, h) = (self.width as f32, self.height as f32);
        if self.ball {
            return 16.0 / (w * h);
        }
        // sin(πr) = sin θ = √(1 − z²), with r = θ/π.
        let r = v.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
        let k = if r > 1e-6 { (1.0 - v.z * v.z).max(0.0).sqrt() / r } else { std::f32::consts::PI };
        std::f32::consts::PI * k * 4.0 / (w * h)
    }

    /// The footprint of the whole pixel square inside the disc, also for rim pixels whose centre
    /// lies outside it, so that all pixels sum to 4π.
    pub(crate) fn solid_angle(&self, x: usize, y: usize) -> f64 {
        let (w, h) = (self.width as f64, self.height as f64);
        let a0 = 2.0 * x as f64 / w - 1.0;
        let a1 = 2.0 * (x + 1) as f64 / w - 1.0;
        let b0 = 1.0 - 2.0 * (y + 1) as f64 / h;
        let b1 = 1.0 - 2.0 * y as f64 / h;
        // Corners inside the disc: the mirror ball is exactly equal-area there.
        let inside = [(a0, b0), (a1, b0), (a0, b1), (a1, b1)].iter().all(|(a, b)| a * a + b * b <= 1.0);
        if self.ball && inside {
            return 4.0 * (a1 - a0) * (b1 - b0);
        }
        let corners = [(a0, b0), (a1, b0), (a1, b1), (a0, b1)];
        let total: f64 = (0..4).map(|i| radial_edge(self.ball, corners[i], corners[(i + 1) % 4])).sum();
        total.max(0.0)
    }

    /// n·v = √((1 + z)/2) for the ball, the ratio of its radial to tangential resolution; 1 for
    /// the angular map, which samples all directions evenly enough.
    pub(crate) fn reliability(&self, v: Vec3) -> f32 {
        if self.ball { ((1.0 + v.z) * 0.5).max(0.0).sqrt() } else { 1.0 }
    }

    /// [`Radial::reliability`]'s lower bound: 0 toward the ball's rim, 1 for the angular map.
    pub(crate) fn least_reliability(&self) -> f32 {
        if self.ball { 0.0 } else { 1.0 }
    }

    /// Bilinear over the taps inside the disc only; the nearest pixel where none is.
    pub(crate) fn sample(&self, image: &HdrImage, (px, py): (f32, f32)) -> [f32; 3] {
        let (fx, fy) = (px - 0.5, py - 0.5);
        let (x0, y0) = (floor(fx), floor(fy));
        let (wx, wy) = (fx - x0, fy - y0);
        let mut acc = [0.0f32; 3];
        let mut wsum = 0.0;
        for (dx, dy, wt) in [
            (0, 0, (1.0 - wx) * (1.0 - wy)),
            (1, 0, wx * (1.0 - wy)),
            (0, 1, (1.0 - wx) * wy),
            (1, 1, wx * wy),
        ] {
            let (x, y) = (x0 as i64 + dx, y0 as i64 + dy);
            if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
                continue;
            }
            let (x, y) = (x as usize, y as usize);
            if !self.is_valid(x, y) || wt <= 0.0 {
                continue;
            }
            let v = image.get(x, y);
            for c in 0..3 {
                acc[c] += wt * v[c];
            }
            wsum += wt;
        }
        if wsum > 0.0 {
            return acc.map(|c| c / wsum);
        }
        let x = (floor(px).max(0.0) as usize).min(self.width - 1);
        let y = (floor(py).max(0.0) as usize).min(self.height - 1);
        image.get(x, y)
    }
}

/// P(r)/r² for a radial mapping, where P(r) = 1 − cos θ(r) is the solid angle per radian of
/// azimuth inside radius r (mirror ball: θ = 2 asin r, so P = 2r²; angular: θ = πr).
fn radial_p_over_r2(ball: bool, r: f64) -> f64 {
    if ball {
        return 2.0;
    }
    if r < 1e-4 {
        return PI * PI / 2.0 * (1.0 - PI * PI * r * r / 12.0);
    }
    let h = (PI * r / 2.0).sin();
    2.0 * h * h / (r * r)
}

/// Where the segment `p0 → p1` crosses the unit circle, as parameters in (0, 1), with 0 and 1,
/// sorted.
fn rim_cuts(p0: (f64, f64), d: (f64, f64)) -> Vec<f64> {
    let qa = d.0 * d.0 + d.1 * d.1;
    let qb = 2.0 * (p0.0 * d.0 + p0.1 * d.1);
    let qc = p0.0 * p0.0 + p0.1 * p0.1 - 1.0;
    let mut cuts = vec![0.0, 1.0];
    let disc = qb * qb - 4.0 * qa * qc;
    if qa > 0.0 && disc > 0.0 {
        for t in [(-qb - disc.sqrt()) / (2.0 * qa), (-qb + disc.sqrt()) / (2.0 * qa)] {
            if t > 0.0 && t < 1.0 {
                cuts.push(t);
            }
        }
    }
    cuts.sort_by(f64::total_cmp);
    cuts
}

/// ∮ P(min(r, 1)) dφ along the segment `p0 → p1` of a pixel's boundary.
///
/// By Green's theorem the solid angle of a region of the disc is the integral of P(r) dφ around
/// its boundary; capping P at P(1) = 2 makes the same integral cover squares that cross the rim.
fn radial_edge(ball: bool, p0: (f64, f64), p1: (f64, f64)) -> f64 {
    let (dx, dy) = (p1.0 - p0.0, p1.1 - p0.1);
    let cross = p0.0 * dy - p0.1 * dx;
    let at = |t: f64| (p0.0 + t * dx, p0.1 + t * dy);
    let mut total = 0.0;
    for piece in rim_cuts(p0, (dx, dy)).windows(2) {
        let (ta, tb) = (piece[0], piece[1]);
        let tm = 0.5 * (ta + tb);
        let (mx, my) = at(tm);
        if mx * mx + my * my >= 1.0 {
            // Outside the disc P = 2, and ∫ dφ is the swept angle.
            let ((ax, ay), (bx, by)) = (at(ta), at(tb));
            total += 2.0 * (ax * by - ay * bx).atan2(ax * bx + ay * by);
        } else {
            // dφ = (x dy − y dx)/r², and x dy − y dx = cross · dt along a line.
            let half = 0.5 * (tb - ta);
            let sum: f64 = GAUSS_8
                .iter()
                .map(|(node, weight)| {
                    let (x, y) = at(tm + half * node);
                    weight * radial_p_over_r2(ball, (x * x + y * y).sqrt())
                })
                .sum();
            total += sum * half * cross;
        }
    }
    total
}

/// Gauss–Legendre nodes and weights on [−1, 1], 8 points: exact for polynomials of degree 15.
const GAUSS_8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];
