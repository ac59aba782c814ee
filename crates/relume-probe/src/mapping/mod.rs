//! How an image's pixels map to directions: lat-long, mirror ball, angular and cube layouts.
//!
//! Every formula here is written once in `docs/conventions.md`. Image coordinates are continuous:
//! `px` runs from 0 at the left edge to `width` at the right edge, `py` from 0 at the top to
//! `height` at the bottom, so pixel `(x, y)` has its centre at `(x + ½, y + ½)`.

pub mod cube;
pub mod latlong;
mod radial;

use crate::direction::Direction;
use crate::error::{Error, ErrorKind, Result};
use crate::image::HdrImage;

pub use self::cube::FACE_NAMES;
use self::cube::{Cube, CubeLayout};
use self::latlong::LatLong;
use self::radial::Radial;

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

    /// Guesses the mapping from an image's shape; [`ErrorKind::UnknownMapping`] for a square
    /// (a mirror ball or an angular map) or a shape no mapping has.
    pub fn detect(width: usize, height: usize) -> Result<Mapping> {
        let unknown = |detail: String| Error::new("image", ErrorKind::UnknownMapping, detail);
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
            Err(unknown(format!("a square {width}x{height} image is either a mirror ball or an angular map")))
        } else {
            Err(unknown(format!("cannot tell the mapping of a {width}x{height} image: its shape fits none")))
        }
    }
}

/// A mapping at a fixed image size: every geometric question about its pixels, answered by its
/// family (lat-long, radial or cube) through one exhaustive dispatch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    mapping: Mapping,
    width: usize,
    height: usize,
    layout: Layout,
}

/// A cube map pixel within its face: `axis + s·S + t·T` is the face's direction at (s, t) in
/// [−1, 1]², with s growing with `column` and t with `row`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePixel {
    /// Column within the face.
    pub column: usize,
    /// Row within the face.
    pub row: usize,
    /// The face's axis.
    pub axis: glam::Vec3,
    /// The direction of increasing column.
    pub s: glam::Vec3,
    /// The direction of increasing row.
    pub t: glam::Vec3,
}

/// The three families of mappings.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Layout {
    LatLong(LatLong),
    Radial(Radial),
    Cube(Cube),
}

/// `v.floor()` without the library call that `f32::floor` is on baseline x86-64, which has no
/// floor instruction (libm's showed up in profiles): truncation, corrected below zero. From 2²³
/// up every f32 is an integer already, so it is std's floor for every f32.
pub fn floor(v: f32) -> f32 {
    if v.abs() >= 8_388_608.0 || v.is_nan() {
        return v;
    }
    let t = v as i32 as f32;
    if t > v { t - 1.0 } else { t }
}

/// Every pixel's solid angle, from [`Geometry::shared_solid_angles`].
pub struct SolidAngles {
    geometry: Geometry,
    shared: Shared,
}

/// What a mapping's pixels share of their solid angles.
enum Shared {
    /// One a row.
    Rows(Vec<f64>),
    /// One face's, row-major, which every face repeats.
    Face(Vec<f64>),
    /// Nothing: each pixel's own.
    Each,
}

impl SolidAngles {
    /// The exact solid angle of pixel `(x, y)`; 0 where the mapping has no pixel.
    pub fn at(&self, x: usize, y: usize) -> f64 {
        let g = &self.geometry;
        match (&self.shared, g.face_size()) {
            (Shared::Rows(rows), _) => rows[y],
            (Shared::Face(face), Some(n)) if g.is_valid(x, y) => face[(y % n) * n + x % n],
            (Shared::Face(_), _) => 0.0,
            (Shared::Each, _) => g.solid_angle(x, y),
        }
    }

    /// The exact solid angle of the pixel at row-major index `i`.
    pub fn at_index(&self, i: usize) -> f64 {
        self.at(i % self.geometry.width, i / self.geometry.width)
    }
}

impl Geometry {
    /// The geometry of `mapping` on a `width × height` image; fails on a wrong aspect ratio.
    pub fn new(mapping: Mapping, width: usize, height: usize) -> Result<Geometry> {
        mapping
            .check_size(width, height)
            .map_err(|reason| Error::new(mapping.name(), ErrorKind::WrongShape, reason))?;
        let cube = |layout| Layout::Cube(Cube::new(layout, width, height));
        let layout = match mapping {
            Mapping::LatLong => Layout::LatLong(LatLong { width, height }),
            Mapping::MirrorBall => Layout::Radial(Radial::new(true, width, height)),
            Mapping::Angular => Layout::Radial(Radial::new(false, width, height)),
            Mapping::CubeStrip => cube(CubeLayout::ExrStrip),
            Mapping::CubeFaces => cube(CubeLayout::GlStrip),
            Mapping::CubeRow => cube(CubeLayout::GlRow),
            Mapping::CubeCrossH => cube(CubeLayout::GlCrossH),
            Mapping::CubeCrossV => cube(CubeLayout::GlCrossV),
        };
        Ok(Geometry { mapping, width, height, layout })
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
    /// A cube map pixel's place in its face, with the face's frame: every face's pixel
    /// `(column, row)` covers the same patch of its face, so solid angles and other integrals
    /// over pixels can be computed once per face position. `None` for other mappings and for a
    /// cross's empty tiles.
    pub fn face_pixel(&self, x: usize, y: usize) -> Option<FacePixel> {
        match &self.layout {
            Layout::Cube(c) => c.face_pixel(x, y),
            Layout::LatLong(_) | Layout::Radial(_) => None,
        }
    }

    /// The side of a cube face in pixels; `None` for the other mappings.
    pub fn face_size(&self) -> Option<usize> {
        match &self.layout {
            Layout::Cube(c) => Some(c.face_size),
            Layout::LatLong(_) | Layout::Radial(_) => None,
        }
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
        match &self.layout {
            Layout::LatLong(l) => l.direction_and_density(px, py),
            Layout::Radial(r) => r.direction_and_density(px, py),
            Layout::Cube(c) => c.direction_and_density(px, py),
        }
    }

    /// [`Geometry::direction_and_density`] at each of `parts` × `parts` points spread evenly
    /// over pixel `(x, y)`, at offsets (k + 1/2)/parts, row by row: the same values, to the
    /// bit, found with fewer sines where the mapping is separable (a lat-long).
    pub fn sub_pixel_directions(&self, x: usize, y: usize, parts: usize) -> Vec<Option<(Direction, f32)>> {
        let offsets = |at: usize| (0..parts).map(move |k| at as f32 + (k as f32 + 0.5) / parts as f32);
        let (xs, ys): (Vec<f32>, Vec<f32>) = (offsets(x).collect(), offsets(y).collect());
        match &self.layout {
            Layout::LatLong(l) => l.grid_directions(&xs, &ys),
            _ => ys
                .iter()
                .flat_map(|&py| xs.iter().map(move |&px| self.direction_and_density(px, py)))
                .collect(),
        }
    }

    /// The direction through the centre of pixel `(x, y)`, or `None` for an invalid pixel.
    pub fn pixel_direction(&self, x: usize, y: usize) -> Option<Direction> {
        self.direction_at(x as f32 + 0.5, y as f32 + 0.5)
    }

    /// Whether pixel `(x, y)` stores a direction.
    #[inline]
    pub fn is_valid(&self, x: usize, y: usize) -> bool {
        match &self.layout {
            Layout::LatLong(_) => true,
            Layout::Radial(r) => r.is_valid(x, y),
            Layout::Cube(c) => c.is_valid(x, y),
        }
    }

    /// The per-pixel validity mask, row-major.
    pub fn validity_mask(&self) -> Vec<bool> {
        (0..self.len()).map(|i| self.is_valid(i % self.width, i / self.width)).collect()
    }

    /// The continuous image point that shows direction `d`.
    pub fn point_of(&self, d: Direction) -> (f32, f32) {
        match &self.layout {
            Layout::LatLong(l) => l.point_of(d.vec()),
            Layout::Radial(r) => r.point_of(d.vec()),
            Layout::Cube(c) => c.point_of(d.vec()),
        }
    }

    /// The pixel that holds direction `d` (clamped into the image; into its face for cubes).
    pub fn pixel_of(&self, d: Direction) -> (usize, usize) {
        let clamped = |(px, py): (f32, f32)| {
            let (x, y) = (floor(px).max(0.0) as usize, floor(py).max(0.0) as usize);
            (x.min(self.width - 1), y.min(self.height - 1))
        };
        match &self.layout {
            Layout::LatLong(l) => clamped(l.point_of(d.vec())),
            Layout::Radial(r) => clamped(r.point_of(d.vec())),
            Layout::Cube(c) => c.pixel_of(d.vec()),
        }
    }

    /// dΩ per unit of image area (one pixel = area 1) at a continuous point; 0 where invalid.
    pub fn density(&self, px: f32, py: f32) -> f32 {
        self.direction_and_density(px, py).map_or(0.0, |(_, density)| density)
    }

    /// dΩ per unit of image area at the point that shows direction `d`: [`Geometry::density`]
    /// without the trip through image coordinates.
    pub fn density_toward(&self, d: Direction) -> f32 {
        match &self.layout {
            Layout::LatLong(l) => l.density_toward(d.vec()),
            Layout::Radial(r) => r.density_toward(d.vec()),
            Layout::Cube(c) => c.density_toward(d.vec()),
        }
    }

    /// The exact solid angle of pixel `(x, y)`'s footprint on the sphere, in steradians.
    ///
    /// For the radial mappings this is the footprint of the whole pixel square inside the disc,
    /// also for rim pixels whose centre lies outside it, so that all pixels sum to 4π.
    pub fn solid_angle(&self, x: usize, y: usize) -> f64 {
        match &self.layout {
            Layout::LatLong(l) => l.solid_angle(x, y),
            Layout::Radial(r) => r.solid_angle(x, y),
            Layout::Cube(c) => c.solid_angle(x, y),
        }
    }

    /// A lat-long's solid angle per pixel row, which every pixel of the row shares: one
    /// evaluation a row, no per-pixel trigonometry. `None` for other mappings.
    pub fn row_solid_angles(&self) -> Option<Vec<f64>> {
        match &self.layout {
            Layout::LatLong(l) => Some((0..self.height).map(|y| l.solid_angle(0, y)).collect()),
            _ => None,
        }
    }

    /// Every pixel's exact solid angle, as [`Geometry::solid_angle`] gives it, from what the
    /// mapping's pixels share: a lat-long row's one value, a cube face's table for all six. A
    /// pixel at a time, four arctangents each, took 60% of `probe info` on a 512² cube.
    pub fn shared_solid_angles(&self) -> SolidAngles {
        let shared = match &self.layout {
            Layout::LatLong(_) => Shared::Rows(self.row_solid_angles().unwrap_or_default()),
            Layout::Cube(c) => Shared::Face(c.face_solid_angles()),
            Layout::Radial(_) => Shared::Each,
        };
        SolidAngles { geometry: *self, shared }
    }

    /// The exact solid angle of every pixel, row-major.
    pub fn solid_angles(&self) -> Vec<f64> {
        use crate::par::prelude::*;
        let shared = self.shared_solid_angles();
        (0..self.len()).into_par_iter().map(|i| shared.at_index(i)).collect()
    }

    /// How far a stored direction can be trusted, in [0, 1].
    ///
    /// A mirror ball compresses the directions near −Z into its rim, where the radial stretch
    /// dθ/dr grows without bound; the reliability is the ball's n·v = √((1 + z)/2), the ratio of
    /// its radial to tangential resolution. Every other mapping samples all directions evenly
    /// enough to return 1.
    pub fn reliability(&self, d: Direction) -> f32 {
        match &self.layout {
            Layout::Radial(r) => r.reliability(d.vec()),
            Layout::LatLong(_) | Layout::Cube(_) => 1.0,
        }
    }

    /// A lower bound of [`Geometry::reliability`] over every direction: 0 for the mirror ball,
    /// whose rim's reliability falls toward 0, and 1 for every other mapping.
    pub fn least_reliability(&self) -> f32 {
        match &self.layout {
            Layout::Radial(r) => r.least_reliability(),
            Layout::LatLong(_) | Layout::Cube(_) => 1.0,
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
        match &self.layout {
            Layout::LatLong(l) => l.sample(image, l.point_of(d.vec())),
            Layout::Radial(r) => r.sample(image, r.point_of(d.vec())),
            Layout::Cube(c) => c.sample(image, d.vec()),
        }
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
