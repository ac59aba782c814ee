//! Lat-long (equirectangular) maps, OpenEXR convention: θ = πv from +Y, φ = 2πu from −Z toward
//! +X. Every lat-long formula relume uses — direction, solid angle, inverse, sampling — is here.

use std::f64::consts::PI;

use glam::Vec3;

use super::{atan2, floor, lerp4};
use crate::direction::Direction;
use crate::image::HdrImage;

/// The direction with polar angle θ (from +Y) and longitude φ (0 toward −Z, π/2 toward +X),
/// from their sines and cosines: (sin φ sin θ, cos θ, −cos φ sin θ). Unit length.
#[inline]
pub fn direction(sin_theta: f32, cos_theta: f32, sin_phi: f32, cos_phi: f32) -> Vec3 {
    Vec3::new(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta)
}

/// The exact solid angle of every pixel in row `y` of a `width × height` map:
/// (2π/W)(cos θ₀ − cos θ₁).
pub fn row_solid_angle(y: usize, width: usize, height: usize) -> f64 {
    let t0 = PI * y as f64 / height as f64;
    let t1 = PI * (y + 1) as f64 / height as f64;
    2.0 * PI / width as f64 * (t0.cos() - t1.cos())
}

/// The polar angle θ of row `y`'s centre and the longitude φ of column `x`'s centre.
pub fn pixel_centre_angles(x: usize, y: usize, width: usize, height: usize) -> (f64, f64) {
    (PI * (y as f64 + 0.5) / height as f64, 2.0 * PI * (x as f64 + 0.5) / width as f64)
}

/// A lat-long map at one size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LatLong {
    pub(crate) width: usize,
    pub(crate) height: usize,
}

impl LatLong {
    pub(crate) fn direction_and_density(&self, px: f32, py: f32) -> Option<(Direction, f32)> {
        Some(self.at_angles(self.row_angle(py), self.column_angle(px)))
    }

    /// sin θ and cos θ at row coordinate `py`.
    fn row_angle(&self, py: f32) -> (f32, f32) {
        (std::f32::consts::PI * py / self.height as f32).sin_cos()
    }

    /// sin φ and cos φ at column coordinate `px`.
    fn column_angle(&self, px: f32) -> (f32, f32) {
        (std::f32::consts::TAU * px / self.width as f32).sin_cos()
    }

    /// The direction and density where the row and column angles are `(st, ct)` and `(sp, cp)`.
    fn at_angles(&self, (st, ct): (f32, f32), (sp, cp): (f32, f32)) -> (Direction, f32) {
        use std::f32::consts::{PI, TAU};
        let (w, h) = (self.width as f32, self.height as f32);
        (Direction::from_unit(direction(st, ct, sp, cp)), TAU / w * PI / h * st)
    }

    /// [`LatLong::direction_and_density`] at every point of the grid `xs` × `ys`, row by row:
    /// a row's points share one θ and a column's one φ, so each is found once.
    pub(crate) fn grid_directions(&self, xs: &[f32], ys: &[f32]) -> Vec<Option<(Direction, f32)>> {
        let columns: Vec<(f32, f32)> = xs.iter().map(|&px| self.column_angle(px)).collect();
        let rows = ys.iter().map(|&py| self.row_angle(py));
        rows.flat_map(|row| columns.iter().map(move |&column| Some(self.at_angles(row, column)))).collect()
    }

    pub(crate) fn point_of(&self, v: Vec3) -> (f32, f32) {
        let theta = atan2((1.0 - v.y * v.y).max(0.0).sqrt(), v.y);
        let mut u = atan2(v.x, -v.z) / std::f32::consts::TAU;
        if u < 0.0 {
            u += 1.0;
        }
        (u * self.width as f32, theta / std::f32::consts::PI * self.height as f32)
    }

    pub(crate) fn density_toward(&self, v: Vec3) -> f32 {
        use std::f32::consts::{PI, TAU};
        TAU / self.width as f32 * PI / self.height as f32 * (1.0 - v.y * v.y).max(0.0).sqrt()
    }

    pub(crate) fn solid_angle(&self, _x: usize, y: usize) -> f64 {
        row_solid_angle(y, self.width, self.height)
    }

    /// Bilinear, wrapping in u and clamping in v.
    pub(crate) fn sample(&self, image: &HdrImage, (px, py): (f32, f32)) -> [f32; 3] {
        let (w, h) = (self.width as i64, self.height as i64);
        let (fx, fy) = (px - 0.5, py - 0.5);
        let (x0, y0) = (floor(fx), floor(fy));
        let (wx, wy) = (fx - x0, fy - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        // x0 lies in [−1, W − 1]: wrap with a compare, not a division.
        let xa = if x0 < 0 { x0 + w } else { x0.min(w - 1) } as usize;
        let xb = if x0 + 1 >= w { 0 } else { (x0 + 1).max(0) } as usize;
        let ya = y0.clamp(0, h - 1) as usize;
        let yb = (y0 + 1).clamp(0, h - 1) as usize;
        let p = image.pixels();
        let wd = self.width;
        lerp4([p[ya * wd + xa], p[ya * wd + xb], p[yb * wd + xa], p[yb * wd + xb]], wx, wy)
    }
}
