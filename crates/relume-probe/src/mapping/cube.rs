//! Cube maps: six square faces in one of five layouts. Face order everywhere is +X, −X, +Y, −Y,
//! +Z, −Z; each face is `axis + s·S + t·T` with `s` to the right and `t` down, in [−1, 1].

use glam::Vec3;

use super::{floor, lerp4};
use crate::direction::Direction;
use crate::image::HdrImage;

/// File-name suffixes of the six faces, in face order.
pub const FACE_NAMES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

/// One cube face in a layout: its axis, the directions of increasing column (`s`) and row (`t`),
/// and which tile of the layout grid holds it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Face {
    axis: Vec3,
    s: Vec3,
    t: Vec3,
    col: usize,
    row: usize,
}

const fn face(axis: [f32; 3], s: [f32; 3], t: [f32; 3], col: usize, row: usize) -> Face {
    Face { axis: Vec3::from_array(axis), s: Vec3::from_array(s), t: Vec3::from_array(t), col, row }
}

// OpenEXR, ImfEnvmap.cpp, rewritten for pixel centres: s grows to the right, t downward.
const EXR_STRIP: [Face; 6] = [
    face([1., 0., 0.], [0., 0., 1.], [0., -1., 0.], 0, 0),
    face([-1., 0., 0.], [0., 0., -1.], [0., -1., 0.], 0, 1),
    face([0., 1., 0.], [1., 0., 0.], [0., 0., -1.], 0, 2),
    face([0., -1., 0.], [1., 0., 0.], [0., 0., 1.], 0, 3),
    face([0., 0., 1.], [-1., 0., 0.], [0., -1., 0.], 0, 4),
    face([0., 0., -1.], [1., 0., 0.], [0., -1., 0.], 0, 5),
];

// The OpenGL cube-map table (sc, tc per major axis), placed in the given tiles.
const fn gl_faces(tiles: [(usize, usize); 6], neg_z_turned: bool) -> [Face; 6] {
    let nz = if neg_z_turned {
        face([0., 0., -1.], [1., 0., 0.], [0., 1., 0.], tiles[5].0, tiles[5].1)
    } else {
        face([0., 0., -1.], [-1., 0., 0.], [0., -1., 0.], tiles[5].0, tiles[5].1)
    };
    [
        face([1., 0., 0.], [0., 0., -1.], [0., -1., 0.], tiles[0].0, tiles[0].1),
        face([-1., 0., 0.], [0., 0., 1.], [0., -1., 0.], tiles[1].0, tiles[1].1),
        face([0., 1., 0.], [1., 0., 0.], [0., 0., 1.], tiles[2].0, tiles[2].1),
        face([0., -1., 0.], [1., 0., 0.], [0., 0., -1.], tiles[3].0, tiles[3].1),
        face([0., 0., 1.], [1., 0., 0.], [0., -1., 0.], tiles[4].0, tiles[4].1),
        nz,
    ]
}

const GL_STRIP: [Face; 6] = gl_faces([(0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (0, 5)], false);
const GL_CROSS_H: [Face; 6] = gl_faces([(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)], false);
const GL_ROW: [Face; 6] = gl_faces([(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (5, 0)], false);
const GL_CROSS_V: [Face; 6] = gl_faces([(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (1, 3)], true);

/// The face a direction falls on (its major axis), in face order.
#[inline]
pub fn face_index(v: Vec3) -> usize {
    let a = v.abs();
    if a.x >= a.y && a.x >= a.z {
        usize::from(v.x < 0.0)
    } else if a.y >= a.z {
        2 + usize::from(v.y < 0.0)
    } else {
        4 + usize::from(v.z < 0.0)
    }
}

/// The face `v` falls on and its coordinates `(s, t)` in [−1, 1] in OpenEXR's face frames
/// (the `cube-strip` layout): one cube projection for every caller that bins directions.
pub fn face_coordinates(v: Vec3) -> (usize, f32, f32) {
    let index = face_index(v);
    let f = &EXR_STRIP[index];
    let major = v.dot(f.axis);
    (index, v.dot(f.s) / major, v.dot(f.t) / major)
}

/// The five cube layouts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CubeLayout {
    /// OpenEXR's strip, top to bottom.
    ExrStrip,
    /// Six files in OpenGL orientation, held as a strip.
    GlStrip,
    /// Six faces left to right.
    GlRow,
    /// The 4 × 3 horizontal cross.
    GlCrossH,
    /// The 3 × 4 vertical cross.
    GlCrossV,
}

/// The empty tile marker.
const NO_FACE: u8 = u8::MAX;

/// A cube layout at one size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cube {
    faces: &'static [Face; 6],
    pub(crate) face_size: usize,
    /// The face index in each tile of the layout grid, row-major, or `NO_FACE`.
    tiles: [u8; 24],
    tile_cols: usize,
}

impl Cube {
    /// `layout` at `width × height`, a shape [`super::Mapping::check_size`] has accepted.
    pub(crate) fn new(layout: CubeLayout, width: usize, height: usize) -> Cube {
        let (faces, face_size) = match layout {
            CubeLayout::ExrStrip => (&EXR_STRIP, width),
            CubeLayout::GlStrip => (&GL_STRIP, width),
            CubeLayout::GlRow => (&GL_ROW, height),
            CubeLayout::GlCrossH => (&GL_CROSS_H, width / 4),
            CubeLayout::GlCrossV => (&GL_CROSS_V, width / 3),
        };
        let tile_cols = width / face_size;
        let mut tiles = [NO_FACE; 24];
        for (i, f) in faces.iter().enumerate() {
            tiles[f.row * tile_cols + f.col] = i as u8;
        }
        Cube { faces, face_size, tiles, tile_cols }
    }

    /// The face in the tile holding image point `(px, py)`, with the tile's origin.
    fn tile_at(&self, px: f32, py: f32) -> Option<(&'static Face, f32, f32)> {
        let n = self.face_size as f32;
        if !(px >= 0.0 && py >= 0.0) {
            return None;
        }
        let (col, row) = (floor(px / n), floor(py / n));
        let (c, r) = (col as usize, row as usize);
        if c >= self.tile_cols || r * self.tile_cols + c >= 24 {
            return None;
        }
        let index = self.tiles[r * self.tile_cols + c];
        (index != NO_FACE).then(|| (&self.faces[index as usize], col * n, row * n))
    }

    /// The face `v` falls on and its coordinates `s, t` in this layout's face frame.
    fn face_of(&self, v: Vec3) -> (usize, f32, f32) {
        let index = face_index(v);
        let f = &self.faces[index];
        let major = v.dot(f.axis);
        (index, v.dot(f.s) / major, v.dot(f.t) / major)
    }

    pub(crate) fn direction_and_density(&self, px: f32, py: f32) -> Option<(Direction, f32)> {
        let n = self.face_size as f32;
        let (f, x0, y0) = self.tile_at(px, py)?;
        let s = (px - x0) / n * 2.0 - 1.0;
        let t = (py - y0) / n * 2.0 - 1.0;
        let v = f.axis + s * f.s + t * f.t;
        // |v|² = 1 + s² + t², and the face's dΩ/dA = (2/N)² / |v|³.
        let inv_len = 1.0 / v.length();
        Some((Direction::from_unit(v * inv_len), 4.0 / (n * n) * inv_len * inv_len * inv_len))
    }

    pub(crate) fn point_of(&self, v: Vec3) -> (f32, f32) {
        let (index, s, t) = self.face_of(v);
        let f = &self.faces[index];
        let n = self.face_size as f32;
        (f.col as f32 * n + (s + 1.0) * 0.5 * n, f.row as f32 * n + (t + 1.0) * 0.5 * n)
    }

    /// The pixel holding `v`, kept inside its own face's tile when it lies on a face edge.
    pub(crate) fn pixel_of(&self, v: Vec3) -> (usize, usize) {
        let (px, py) = self.point_of(v);
        let (x, y) = (floor(px).max(0.0) as usize, floor(py).max(0.0) as usize);
        let f = &self.faces[face_index(v)];
        let n = self.face_size;
        (x.clamp(f.col * n, f.col * n + n - 1), y.clamp(f.row * n, f.row * n + n - 1))
    }

    pub(crate) fn is_valid(&self, x: usize, y: usize) -> bool {
        self.tile_at(x as f32 + 0.5, y as f32 + 0.5).is_some()
    }

    /// Pixel `(x, y)` within its face, and the face's axis, S and T.
    pub(crate) fn face_pixel(&self, x: usize, y: usize) -> Option<super::FacePixel> {
        let (f, _, _) = self.tile_at(x as f32 + 0.5, y as f32 + 0.5)?;
        let n = self.face_size;
        Some(super::FacePixel { column: x % n, row: y % n, axis: f.axis, s: f.s, t: f.t })
    }

    pub(crate) fn density_toward(&self, v: Vec3) -> f32 {
        // 1 + s² + t² = 1/major², so the cube's dΩ/dA = (2/N)² · |major|³.
        let m = v.abs().max_element();
        let n = self.face_size as f32;
        4.0 / (n * n) * m * m * m
    }

    pub(crate) fn solid_angle(&self, x: usize, y: usize) -> f64 {
        let n = self.face_size;
        if !self.is_valid(x, y) {
            return 0.0;
        }
        self.face_solid_angle(x % n, y % n)
    }

    /// One face's pixels' solid angles, row-major, which every face repeats: one eighth of the
    /// face computed, the rest its mirror images.
    pub(crate) fn face_solid_angles(&self) -> Vec<f64> {
        use crate::par::prelude::*;
        let n = self.face_size;
        let half = n.div_ceil(2);
        let eighth: Vec<f64> = (0..half * half)
            .into_par_iter()
            .map(|k| if k % half <= k / half { self.face_solid_angle(k % half, k / half) } else { 0.0 })
            .collect();
        (0..n * n)
            .map(|k| {
                let (i, j) = eighth_of(n, k % n, k / n);
                eighth[j * half + i]
            })
            .collect()
    }

    /// The solid angle of the pixel at column `i` and row `j` of any face: that of its mirror
    /// image in the face's first eighth, so that every pixel of a symmetric set gets the same
    /// bits however it is asked for.
    fn face_solid_angle(&self, i: usize, j: usize) -> f64 {
        let (i, j) = eighth_of(self.face_size, i, j);
        let (i, j) = (i as f64, j as f64);
        let nf = self.face_size as f64;
        let (s0, s1) = (2.0 * i / nf - 1.0, 2.0 * (i + 1.0) / nf - 1.0);
        let (t0, t1) = (2.0 * j / nf - 1.0, 2.0 * (j + 1.0) / nf - 1.0);
        let area = |s: f64, t: f64| (s * t).atan2((s * s + t * t + 1.0).sqrt());
        (area(s1, t1) - area(s0, t1) - area(s1, t0) + area(s0, t0)).abs()
    }

    /// Bilinear within the face; taps off the face read the neighbouring face's nearest texel.
    pub(crate) fn sample(&self, image: &HdrImage, v: Vec3) -> [f32; 3] {
        let (index, s, t) = self.face_of(v);
        let f = &self.faces[index];
        let n = self.face_size;
        let nf = n as f32;
        let (fx, fy) = ((s + 1.0) * 0.5 * nf - 0.5, (t + 1.0) * 0.5 * nf - 0.5);
        let (x0, y0) = (floor(fx), floor(fy));
        let (wx, wy) = (fx - x0, fy - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        if x0 >= 0 && y0 >= 0 && x0 + 1 < n as i64 && y0 + 1 < n as i64 {
            // All four taps on the face, the common case: two pairs of neighbours in two rows.
            let (w, pixels) = (image.width(), image.pixels());
            let top = (f.row * n + y0 as usize) * w + f.col * n + x0 as usize;
            let (row, next) = (&pixels[top..top + 2], &pixels[top + w..top + w + 2]);
            return lerp4([row[0], row[1], next[0], next[1]], wx, wy);
        }
        let tap = |i: i64, j: i64| -> [f32; 3] {
            if i >= 0 && j >= 0 && i < n as i64 && j < n as i64 {
                return image.get(f.col * n + i as usize, f.row * n + j as usize);
            }
            // Off the face: extend its plane and read the neighbouring face's nearest texel.
            let s = (i as f32 + 0.5) / nf * 2.0 - 1.0;
            let t = (j as f32 + 0.5) / nf * 2.0 - 1.0;
            let off = f.axis + s * f.s + t * f.t;
            let (x, y) = self.pixel_of(Direction::new(off).map_or(v, Direction::vec));
            image.get(x, y)
        };
        lerp4([tap(x0, y0), tap(x0 + 1, y0), tap(x0, y0 + 1), tap(x0 + 1, y0 + 1)], wx, wy)
    }
}

/// Face pixel `(i, j)`'s mirror image in the first eighth of an `n × n` face: the top-left
/// quadrant's pixels on and below its diagonal, `i ≤ j`. The face is symmetric under the
/// square's eight symmetries, and so are its pixels' footprints.
fn eighth_of(n: usize, i: usize, j: usize) -> (usize, usize) {
    let (i, j) = (i.min(n - 1 - i), j.min(n - 1 - j));
    (i.min(j), i.max(j))
}
