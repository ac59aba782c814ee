//! How an image's pixels map to directions: lat-long, mirror ball, angular and cube layouts.
//!
//! Every formula here is written once in `docs/conventions.md`. Image coordinates are continuous:
//! `px` runs from 0 at the left edge to `width` at the right edge, `py` from 0 at the top to
//! `height` at the bottom, so pixel `(x, y)` has its centre at `(x + ½, y + ½)`.

use std::f64::consts::PI;

use glam::Vec3;

use crate::direction::Direction;
use crate::error::{Error, Result};
use crate::image::HdrImage;

/// A probe mapping. Cube variants differ in layout and in each face's orientation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Mapping {
    /// Equirectangular, OpenEXR convention: centre toward +Z, u = 0 toward −Z, top row +Y.
    LatLong,
    /// The paper's sphere map: a mirror ball seen by an orthographic camera on +Z.
    MirrorBall,
    /// Debevec's angular map: radius r maps linearly to the angle π·r from +Z.
    Angular,
    /// OpenEXR's cube: six square faces stacked top to bottom, +X, −X, +Y, −Y, +Z, −Z.
    CubeStrip,
    /// Horizontal cross (4×3 faces), OpenGL face orientation.
    CubeCrossH,
    /// Vertical cross (3×4 faces), OpenGL face orientation, −Z turned 180° under −Y.
    CubeCrossV,
    /// Six faces in OpenGL orientation, held as a 1×6 strip; read and written as six files.
    CubeFaces,
    /// Six faces left to right, +X −X +Y −Y +Z −Z, OpenGL face orientation (a 6:1 row, as game
    /// engines lay out cube maps).
    CubeRow,
}

/// The face order of every cube layout: +X, −X, +Y, −Y, +Z, −Z.
pub const FACE_NAMES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

impl Mapping {
    /// Every mapping, for tests and help texts.
    pub const ALL: [Mapping; 8] = [
        Mapping::LatLong,
        Mapping::MirrorBall,
        Mapping::Angular,
        Mapping::CubeStrip,
        Mapping::CubeCrossH,
        Mapping::CubeCrossV,
        Mapping::CubeFaces,
        Mapping::CubeRow,
    ];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Mapping::LatLong => "latlong",
            Mapping::MirrorBall => "mirrorball",
            Mapping::Angular => "angular",
            Mapping::CubeStrip => "cube-strip",
            Mapping::CubeCrossH => "cube-cross-h",
            Mapping::CubeCrossV => "cube-cross-v",
            Mapping::CubeFaces => "cube-faces",
            Mapping::CubeRow => "cube-row",
        }
    }

    /// The mapping with this [`Mapping::name`].
    pub fn from_name(name: &str) -> Option<Mapping> {
        Mapping::ALL.into_iter().find(|m| m.name() == name)
    }

    /// The image size for the natural size `n`: the lat-long width, the ball's side, or the
    /// cube's face size.
    pub fn size_for(self, n: usize) -> (usize, usize) {
        let n = n.max(1);
        match self {
            Mapping::LatLong => (2 * n.div_ceil(2), n.div_ceil(2)),
            Mapping::MirrorBall | Mapping::Angular => (n, n),
            Mapping::CubeStrip | Mapping::CubeFaces => (n, 6 * n),
            Mapping::CubeRow => (6 * n, n),
            Mapping::CubeCrossH => (4 * n, 3 * n),
            Mapping::CubeCrossV => (3 * n, 4 * n),
        }
    }

    /// Why `width × height` cannot hold this mapping, if it cannot.
    pub fn check_size(self, width: usize, height: usize) -> Result<(), String> {
        let ok = width > 0
            && height > 0
            && match self {
                Mapping::LatLong => width == 2 * height,
                Mapping::MirrorBall | Mapping::Angular => width == height,
                Mapping::CubeStrip | Mapping::CubeFaces => height == 6 * width,
                Mapping::CubeRow => width == 6 * height,
                Mapping::CubeCrossH => 3 * width == 4 * height,
                Mapping::CubeCrossV => 4 * width == 3 * height,
            };
        if ok {
            return Ok(());
        }
        let need = match self {
            Mapping::LatLong => "2:1 (width = 2 × height)",
            Mapping::MirrorBall | Mapping::Angular => "1:1 (a square crop around the ball)",
            Mapping::CubeStrip | Mapping::CubeFaces => "1:6 (six square faces stacked)",
            Mapping::CubeRow => "6:1 (six square faces in a row)",
            Mapping::CubeCrossH => "4:3 (a horizontal cross of square faces)",
            Mapping::CubeCrossV => "3:4 (a vertical cross of square faces)",
        };
        Err(format!("a {width}x{height} image cannot be {}: it must be {need}", self.name()))
    }

    /// Guesses the mapping from an image's shape. Square images are ambiguous and fail.
    pub fn detect(width: usize, height: usize) -> Result<Mapping, String> {
        if width == 2 * height {
            Ok(Mapping::LatLong)
        } else if height == 6 * width {
            Ok(Mapping::CubeStrip)
        } else if width == 6 * height {
            Ok(Mapping::CubeRow)
        } else if 3 * width == 4 * height {
            Ok(Mapping::CubeCrossH)
        } else if 4 * width == 3 * height {
            Ok(Mapping::CubeCrossV)
        } else if width == height {
            Err(format!(
                "a square {width}x{height} image is either a mirror ball or an angular map: give --mapping mirrorball or --mapping angular"
            ))
        } else {
            Err(format!("cannot tell the mapping of a {width}x{height} image: give --mapping"))
        }
    }

    fn is_cube(self) -> bool {
        matches!(
            self,
            Mapping::CubeStrip
                | Mapping::CubeCrossH
                | Mapping::CubeCrossV
                | Mapping::CubeFaces
                | Mapping::CubeRow
        )
    }
}

/// One cube face in a layout: its axis, the directions of increasing column (`s`) and row (`t`),
/// and which tile of the layout grid holds it.
#[derive(Clone, Copy)]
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

/// The faces of a cube layout; the radial and lat-long mappings have none and never ask.
fn layout_faces(mapping: Mapping) -> &'static [Face; 6] {
    match mapping {
        Mapping::CubeStrip => &EXR_STRIP,
        Mapping::CubeFaces => &GL_STRIP,
        Mapping::CubeRow => &GL_ROW,
        Mapping::CubeCrossH => &GL_CROSS_H,
        _ => &GL_CROSS_V,
    }
}

/// A mapping at a fixed image size: every geometric question about its pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    mapping: Mapping,
    width: usize,
    height: usize,
    face_size: usize,
    /// For cube layouts: the face index in each tile of the layout grid, row-major, or `NO_FACE`.
    tiles: [u8; 24],
    tile_cols: usize,
    /// 2/W and 2/H, for the disc coordinates of the radial mappings.
    two_over: (f32, f32),
}

const NO_FACE: u8 = u8::MAX;

/// `floor` for the values image coordinates take; baseline x86-64 has no floor instruction and
/// libm's showed up in profiles.
fn floor(v: f32) -> f32 {
    let t = v as i32 as f32;
    if t > v { t - 1.0 } else { t }
}

impl Geometry {
    /// The geometry of `mapping` on a `width × height` image; fails on a wrong aspect ratio.
    pub fn new(mapping: Mapping, width: usize, height: usize) -> Result<Geometry> {
        mapping.check_size(width, height).map_err(|reason| Error::invalid(mapping.name(), reason))?;
        let face_size = match mapping {
            Mapping::CubeStrip | Mapping::CubeFaces => width,
            Mapping::CubeRow => height,
            Mapping::CubeCrossH => width / 4,
            Mapping::CubeCrossV => width / 3,
            _ => 0,
        };
        let mut tiles = [NO_FACE; 24];
        let tile_cols = width.checked_div(face_size).unwrap_or(0);
        if face_size > 0 {
            for (i, f) in layout_faces(mapping).iter().enumerate() {
                tiles[f.row * tile_cols + f.col] = i as u8;
            }
        }
        let two_over = (2.0 / width as f32, 2.0 / height as f32);
        Ok(Geometry { mapping, width, height, face_size, tiles, tile_cols, two_over })
    }

    /// The mapping.
    pub fn mapping(&self) -> Mapping {
        self.mapping
    }
    /// Image width.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Image height.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Pixel count.
    pub fn len(&self) -> usize {
        self.width * self.height
    }
    /// Never true: a geometry has at least one pixel.
    pub fn is_empty(&self) -> bool {
        false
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
        (index != NO_FACE).then(|| (&self.faces()[index as usize], col * n, row * n))
    }

    fn faces(&self) -> &'static [Face; 6] {
        layout_faces(self.mapping)
    }

    /// Disc coordinates `(a, b)` of an image point, for the radial mappings.
    fn disc(&self, px: f32, py: f32) -> (f32, f32) {
        (px * self.two_over.0 - 1.0, 1.0 - py * self.two_over.1)
    }

    /// The direction at a continuous image point, or `None` where no direction is stored
    /// (outside a ball's disc, or in a cross's empty tiles).
    pub fn direction_at(&self, px: f32, py: f32) -> Option<Direction> {
        self.direction_and_density(px, py).map(|(d, _)| d)
    }

    /// The direction at an image point together with dΩ per unit image area there (one pixel
    /// has area 1): both come from the same intermediate values, which the resampler needs for
    /// every sub-sample.
    pub fn direction_and_density(&self, px: f32, py: f32) -> Option<(Direction, f32)> {
        use std::f32::consts::{PI, TAU};
        let (w, h) = (self.width as f32, self.height as f32);
        match self.mapping {
            Mapping::LatLong => {
                let (st, ct) = (PI * py / h).sin_cos();
                let (sp, cp) = (TAU * px / w).sin_cos();
                let d = Direction::from_unit(Vec3::new(sp * st, ct, -cp * st));
                Some((d, TAU / w * PI / h * st))
            }
            Mapping::MirrorBall => {
                let (a, b) = self.disc(px, py);
                let r2 = a * a + b * b;
                if r2 > 1.0 {
                    return None;
                }
                let c = (1.0 - r2).sqrt();
                // r = 2(n·v)n − v with v = +Z; the ball is equal-area: dΩ = 4 da db.
                let d = Direction::from_unit(Vec3::new(2.0 * c * a, 2.0 * c * b, 2.0 * c * c - 1.0));
                Some((d, 16.0 / (w * h)))
            }
            Mapping::Angular => {
                let (a, b) = self.disc(px, py);
                let r = (a * a + b * b).sqrt();
                if r > 1.0 {
                    return None;
                }
                let (st, ct) = (PI * r).sin_cos();
                // sin(πr)/r stays finite at the centre.
                let k = if r > 1e-6 { st / r } else { PI };
                let d = Direction::new(Vec3::new(k * a, k * b, ct))?;
                Some((d, PI * k * 4.0 / (w * h)))
            }
            _ => {
                let n = self.face_size as f32;
                let (f, x0, y0) = self.tile_at(px, py)?;
                let s = (px - x0) / n * 2.0 - 1.0;
                let t = (py - y0) / n * 2.0 - 1.0;
                let v = f.axis + s * f.s + t * f.t;
                // |v|² = 1 + s² + t², and the face's dΩ/dA = (2/N)² / |v|³.
                let inv_len = 1.0 / v.length();
                let d = Direction::from_unit(v * inv_len);
                Some((d, 4.0 / (n * n) * inv_len * inv_len * inv_len))
            }
        }
    }

    /// The direction through the centre of pixel `(x, y)`, or `None` for an invalid pixel.
    pub fn pixel_direction(&self, x: usize, y: usize) -> Option<Direction> {
        self.direction_at(x as f32 + 0.5, y as f32 + 0.5)
    }

    /// Whether pixel `(x, y)` stores a direction.
    pub fn is_valid(&self, x: usize, y: usize) -> bool {
        match self.mapping {
            Mapping::LatLong | Mapping::CubeStrip | Mapping::CubeFaces | Mapping::CubeRow => true,
            Mapping::MirrorBall | Mapping::Angular => {
                let (a, b) = self.disc(x as f32 + 0.5, y as f32 + 0.5);
                a * a + b * b <= 1.0
            }
            _ => self.tile_at(x as f32 + 0.5, y as f32 + 0.5).is_some(),
        }
    }

    /// The per-pixel validity mask, row-major.
    pub fn validity_mask(&self) -> Vec<bool> {
        (0..self.len()).map(|i| self.is_valid(i % self.width, i / self.width)).collect()
    }

    /// The cube face a direction falls on, and its face coordinates `s, t` in [−1, 1].
    fn cube_face_of(&self, d: Vec3) -> (usize, f32, f32) {
        let a = d.abs();
        let index = if a.x >= a.y && a.x >= a.z {
            if d.x >= 0.0 { 0 } else { 1 }
        } else if a.y >= a.z {
            if d.y >= 0.0 { 2 } else { 3 }
        } else if d.z >= 0.0 {
            4
        } else {
            5
        };
        let f = &self.faces()[index];
        let major = d.dot(f.axis);
        (index, d.dot(f.s) / major, d.dot(f.t) / major)
    }

    /// The continuous image point that shows direction `d`.
    pub fn point_of(&self, d: Direction) -> (f32, f32) {
        let v = d.vec();
        match self.mapping {
            Mapping::LatLong => {
                let theta = atan2((1.0 - v.y * v.y).max(0.0).sqrt(), v.y);
                let mut u = atan2(v.x, -v.z) / std::f32::consts::TAU;
                if u < 0.0 {
                    u += 1.0;
                }
                (u * self.width as f32, theta / std::f32::consts::PI * self.height as f32)
            }
            Mapping::MirrorBall | Mapping::Angular => {
                let (a, b) = if self.mapping == Mapping::MirrorBall {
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
            _ => {
                let (index, s, t) = self.cube_face_of(v);
                let f = &self.faces()[index];
                let n = self.face_size as f32;
                (f.col as f32 * n + (s + 1.0) * 0.5 * n, f.row as f32 * n + (t + 1.0) * 0.5 * n)
            }
        }
    }

    /// The pixel that holds direction `d` (clamped into the image).
    pub fn pixel_of(&self, d: Direction) -> (usize, usize) {
        let (px, py) = self.point_of(d);
        let (x, y) = (floor(px).max(0.0) as usize, floor(py).max(0.0) as usize);
        if self.mapping.is_cube() {
            // Keep a direction on a face edge inside its own face tile.
            let (index, _, _) = self.cube_face_of(d.vec());
            let f = &self.faces()[index];
            let n = self.face_size;
            return (x.clamp(f.col * n, f.col * n + n - 1), y.clamp(f.row * n, f.row * n + n - 1));
        }
        (x.min(self.width - 1), y.min(self.height - 1))
    }

    /// dΩ per unit of image area (one pixel = area 1) at a continuous point; 0 where invalid.
    pub fn density(&self, px: f32, py: f32) -> f32 {
        self.direction_and_density(px, py).map_or(0.0, |(_, density)| density)
    }

    /// dΩ per unit of image area at the point that shows direction `d`: [`Geometry::density`]
    /// without the trip through image coordinates.
    pub fn density_toward(&self, d: Direction) -> f32 {
        let (w, h) = (self.width as f32, self.height as f32);
        let v = d.vec();
        match self.mapping {
            Mapping::LatLong => {
                std::f32::consts::TAU / w * std::f32::consts::PI / h * (1.0 - v.y * v.y).max(0.0).sqrt()
            }
            Mapping::MirrorBall => 16.0 / (w * h),
            Mapping::Angular => {
                // sin(πr) = sin θ = √(1 − z²), with r = θ/π.
                let r = v.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
                let k = if r > 1e-6 { (1.0 - v.z * v.z).max(0.0).sqrt() / r } else { std::f32::consts::PI };
                std::f32::consts::PI * k * 4.0 / (w * h)
            }
            _ => {
                // 1 + s² + t² = 1/major², so the cube's dΩ/dA = (2/N)² · |major|³.
                let m = v.abs().max_element();
                let n = self.face_size as f32;
                4.0 / (n * n) * m * m * m
            }
        }
    }

    /// The exact solid angle of pixel `(x, y)`'s footprint on the sphere, in steradians.
    ///
    /// For the radial mappings this is the footprint of the whole pixel square inside the disc,
    /// also for rim pixels whose centre lies outside it, so that all pixels sum to 4π.
    pub fn solid_angle(&self, x: usize, y: usize) -> f64 {
        let (w, h) = (self.width as f64, self.height as f64);
        match self.mapping {
            Mapping::LatLong => {
                let t0 = PI * y as f64 / h;
                let t1 = PI * (y + 1) as f64 / h;
                2.0 * PI / w * (t0.cos() - t1.cos())
            }
            Mapping::MirrorBall | Mapping::Angular => {
                let a0 = 2.0 * x as f64 / w - 1.0;
                let a1 = 2.0 * (x + 1) as f64 / w - 1.0;
                let b0 = 1.0 - 2.0 * (y + 1) as f64 / h;
                let b1 = 1.0 - 2.0 * y as f64 / h;
                let ball = self.mapping == Mapping::MirrorBall;
                // Corners inside the disc: the mirror ball is exactly equal-area there.
                let inside =
                    [(a0, b0), (a1, b0), (a0, b1), (a1, b1)].iter().all(|(a, b)| a * a + b * b <= 1.0);
                if ball && inside {
                    return 4.0 * (a1 - a0) * (b1 - b0);
                }
                let corners = [(a0, b0), (a1, b0), (a1, b1), (a0, b1)];
                let mut total = 0.0;
                for i in 0..4 {
                    total += radial_edge(ball, corners[i], corners[(i + 1) % 4]);
                }
                total.max(0.0)
            }
            _ => {
                let n = self.face_size;
                if !self.is_valid(x, y) {
                    return 0.0;
                }
                let (i, j) = ((x % n) as f64, (y % n) as f64);
                let nf = n as f64;
                let (s0, s1) = (2.0 * i / nf - 1.0, 2.0 * (i + 1.0) / nf - 1.0);
                let (t0, t1) = (2.0 * j / nf - 1.0, 2.0 * (j + 1.0) / nf - 1.0);
                let area = |s: f64, t: f64| (s * t).atan2((s * s + t * t + 1.0).sqrt());
                (area(s1, t1) - area(s0, t1) - area(s1, t0) + area(s0, t0)).abs()
            }
        }
    }

    /// The exact solid angle of every pixel, row-major.
    pub fn solid_angles(&self) -> Vec<f64> {
        use crate::par::prelude::*;
        if self.mapping == Mapping::LatLong {
            // Lat-long solid angles depend on the row only: one value per row, no per-pixel trig.
            let rows: Vec<f64> = (0..self.height).map(|y| self.solid_angle(0, y)).collect();
            return rows.iter().flat_map(|&omega| std::iter::repeat_n(omega, self.width)).collect();
        }
        (0..self.len()).into_par_iter().map(|i| self.solid_angle(i % self.width, i / self.width)).collect()
    }

    /// How far a stored direction can be trusted, in [0, 1].
    ///
    /// A mirror ball compresses the directions near −Z into its rim, where the radial stretch
    /// dθ/dr grows without bound; the reliability is the ball's n·v = √((1 + z)/2), the ratio of
    /// its radial to tangential resolution. Every other mapping samples all directions evenly
    /// enough to return 1.
    pub fn reliability(&self, d: Direction) -> f32 {
        match self.mapping {
            Mapping::MirrorBall => ((1.0 + d.z()) * 0.5).max(0.0).sqrt(),
            _ => 1.0,
        }
    }

    /// Bilinear radiance for direction `d`. Lat-long wraps in u, cube maps read across face
    /// edges, and the radial maps weight only taps inside the disc. An image of another size
    /// than this geometry's reads as black rather than out of bounds; [`crate::Probe`] never
    /// pairs them wrongly.
    pub fn sample(&self, image: &HdrImage, d: Direction) -> [f32; 3] {
        if image.width() != self.width || image.height() != self.height {
            return [0.0; 3];
        }
        let (px, py) = self.point_of(d);
        match self.mapping {
            Mapping::LatLong => {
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
            Mapping::MirrorBall | Mapping::Angular => {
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
                    acc.map(|c| c / wsum)
                } else {
                    let (x, y) = self.pixel_of(d);
                    image.get(x, y)
                }
            }
            _ => self.sample_cube(image, d),
        }
    }

    fn sample_cube(&self, image: &HdrImage, d: Direction) -> [f32; 3] {
        let (index, s, t) = self.cube_face_of(d.vec());
        let f = &self.faces()[index];
        let n = self.face_size;
        let nf = n as f32;
        let (fx, fy) = ((s + 1.0) * 0.5 * nf - 0.5, (t + 1.0) * 0.5 * nf - 0.5);
        let (x0, y0) = (floor(fx), floor(fy));
        let (wx, wy) = (fx - x0, fy - y0);
        let tap = |i: i64, j: i64| -> [f32; 3] {
            if i >= 0 && j >= 0 && i < n as i64 && j < n as i64 {
                return image.get(f.col * n + i as usize, f.row * n + j as usize);
            }
            // Off the face: extend its plane and read the neighbouring face's nearest texel.
            let s = (i as f32 + 0.5) / nf * 2.0 - 1.0;
            let t = (j as f32 + 0.5) / nf * 2.0 - 1.0;
            let dir = Direction::new(f.axis + s * f.s + t * f.t).unwrap_or(d);
            let (x, y) = self.pixel_of(dir);
            image.get(x, y)
        };
        let (x0, y0) = (x0 as i64, y0 as i64);
        lerp4([tap(x0, y0), tap(x0 + 1, y0), tap(x0, y0 + 1), tap(x0 + 1, y0 + 1)], wx, wy)
    }
}

/// atan2 in f32 with a peak error of about 2e-7 rad, several times faster than libm's.
///
/// Cephes' atanf: reduce |x| to [0, tan π/8] with the identities for π/4 and π/2, then a degree-9
/// odd polynomial. Resampling calls it twice per sub-sample, which made it the hot spot.
pub fn atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    if x == 0.0 {
        return if y > 0.0 {
            FRAC_PI_2
        } else if y < 0.0 {
            -FRAC_PI_2
        } else {
            0.0
        };
    }
    let t = (y / x).abs();
    let (base, t) = if t > 2.414_213_6 {
        (FRAC_PI_2, -1.0 / t)
    } else if t > 0.414_213_57 {
        (FRAC_PI_4, (t - 1.0) / (t + 1.0))
    } else {
        (0.0, t)
    };
    let z = t * t;
    let a = base
        + ((((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * t + t);
    // Back from the first-quadrant angle to the full circle.
    match (x > 0.0, y >= 0.0) {
        (true, true) => a,
        (true, false) => -a,
        (false, true) => PI - a,
        (false, false) => a - PI,
    }
}

fn lerp4(p: [[f32; 3]; 4], wx: f32, wy: f32) -> [f32; 3] {
    let mut out = [0.0; 3];
    for c in 0..3 {
        let top = p[0][c] + (p[1][c] - p[0][c]) * wx;
        let bottom = p[2][c] + (p[3][c] - p[2][c]) * wx;
        out[c] = top + (bottom - top) * wy;
    }
    out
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

/// ∮ P(min(r, 1)) dφ along the segment `p0 → p1` of a pixel's boundary.
///
/// By Green's theorem the solid angle of a region of the disc is the integral of P(r) dφ around
/// its boundary; capping P at P(1) = 2 makes the same integral cover squares that cross the rim.
fn radial_edge(ball: bool, p0: (f64, f64), p1: (f64, f64)) -> f64 {
    let (dx, dy) = (p1.0 - p0.0, p1.1 - p0.1);
    // Split where the segment crosses the unit circle: |p0 + t d|² = 1.
    let qa = dx * dx + dy * dy;
    let qb = 2.0 * (p0.0 * dx + p0.1 * dy);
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
    let cross = p0.0 * dy - p0.1 * dx;
    let mut total = 0.0;
    for piece in cuts.windows(2) {
        let (ta, tb) = (piece[0], piece[1]);
        let tm = 0.5 * (ta + tb);
        let (mx, my) = (p0.0 + tm * dx, p0.1 + tm * dy);
        if mx * mx + my * my >= 1.0 {
            // Outside the disc P = 2, and ∫ dφ is the swept angle.
            let (ax, ay) = (p0.0 + ta * dx, p0.1 + ta * dy);
            let (bx, by) = (p0.0 + tb * dx, p0.1 + tb * dy);
            total += 2.0 * (ax * by - ay * bx).atan2(ax * bx + ay * by);
        } else {
            // dφ = (x dy − y dx)/r², and x dy − y dx = cross · dt along a line.
            let half = 0.5 * (tb - ta);
            let mut sum = 0.0;
            for (node, weight) in GAUSS_8 {
                let t = tm + half * node;
                let (x, y) = (p0.0 + t * dx, p0.1 + t * dy);
                sum += weight * radial_p_over_r2(ball, (x * x + y * y).sqrt());
            }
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
