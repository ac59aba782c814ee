//! A probe as a list of pixel sources: direction, exact solid angle, vector solid angle and
//! radiance per valid pixel, in world space. Every quadrature in this crate runs over it.

use relume_probe::mapping::latlong;
use relume_probe::par::prelude::*;
use relume_probe::{Geometry, HdrImage, Mapping, Probe};

use crate::{Error, Rgb};

/// Valid pixels of a probe (or 2^K × 2^K blocks of them), structure-of-arrays so that the
/// exact sum vectorises.
#[derive(Clone, Debug, Default)]
pub struct PixelSource {
    /// Unit direction of each source (its solid-angle-weighted mean direction), world frame.
    pub direction: Vec<[f32; 3]>,
    /// Exact solid angle Ω_i.
    pub solid_angle: Vec<f32>,
    /// Vector solid angle V_i = ∫_pixel l dΩ: n·V_i is the pixel's exact ∫ n·l dΩ while the
    /// whole pixel lies above the horizon of n.
    pub vector: [Vec<f32>; 3],
    /// Radiance.
    pub radiance: Vec<Rgb<f32>>,
}

/// Gauss–Legendre 2×2 offsets from a pixel centre, in pixel units: ±1/(2√3).
const GAUSS_OFFSET: f32 = 0.288_675_13;

impl PixelSource {
    /// Number of sources.
    pub fn len(&self) -> usize {
        self.radiance.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.radiance.is_empty()
    }

    /// The probe's valid pixels, averaged over 2^`level` × 2^`level` blocks (weighted by solid
    /// angle, so total power is preserved).
    pub fn from_probe(probe: &Probe, level: u32) -> Result<PixelSource, Error> {
        if level > 12 {
            return Err(Error::parameter("level", format!("level {level} is more than 12")));
        }
        let g = *probe.geometry();
        let block = 1usize << level;
        if let Some(face) = g.face_size().filter(|face| block > 1 && face % block != 0) {
            return Err(Error::parameter(
                "level",
                format!("level {level}: the cube face size {face} is not a multiple of {block}"),
            ));
        }
        let rotation = probe.world_from_probe().matrix();
        // Lat-long pixels have closed-form vector solid angles, separable into row and column
        // factors; tabulating them keeps trigonometry out of the per-pixel loop.
        let tables = (g.mapping() == Mapping::LatLong).then(|| LatLongTables::new(g.width(), g.height()));
        if level == 0 {
            return Ok(Self::pixels(&g, probe.image(), tables.as_ref(), rotation));
        }
        Ok(Self::blocks(&g, probe.image(), tables.as_ref(), rotation, block))
    }

    /// Appends `other`'s sources.
    pub fn extend(&mut self, other: PixelSource) {
        self.direction.extend(other.direction);
        self.solid_angle.extend(other.solid_angle);
        for c in 0..3 {
            self.vector[c].extend_from_slice(&other.vector[c]);
        }
        self.radiance.extend(other.radiance);
    }

    /// One source per `block × block` block of valid pixels: their summed vector solid angle and
    /// solid angle, and their power over that solid angle.
    fn blocks(
        g: &Geometry,
        image: &HdrImage,
        tables: Option<&LatLongTables>,
        rotation: glam::Mat3,
        block: usize,
    ) -> PixelSource {
        let (w, h) = (g.width(), g.height());
        // One row of blocks at a time; each block sums its valid pixels.
        let rows: Vec<PixelSource> = (0..h.div_ceil(block))
            .into_par_iter()
            .map(|by| {
                let mut out = PixelSource::default();
                for bx in 0..w.div_ceil(block) {
                    let mut v = [0.0f64; 3];
                    let mut omega = 0.0f64;
                    let mut power = [0.0f64; 3];
                    for y in by * block..((by + 1) * block).min(h) {
                        for x in bx * block..((bx + 1) * block).min(w) {
                            if !g.is_valid(x, y) {
                                continue;
                            }
                            let (pv, po) = pixel_integrals(g, tables, x, y);
                            let l = image.get(x, y);
                            for c in 0..3 {
                                v[c] += pv[c];
                                power[c] += l[c] as f64 * po;
                            }
                            omega += po;
                        }
                    }
                    if omega <= 0.0 {
                        continue;
                    }
                    let vw = rotation * glam::Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
                    out.direction.push(vw.normalize_or_zero().to_array());
                    out.solid_angle.push(omega as f32);
                    for c in 0..3 {
                        out.vector[c].push(vw[c]);
                    }
                    out.radiance.push(power.map(|p| (p / omega) as f32));
                }
                out
            })
            .collect();
        let mut all = PixelSource::default();
        for r in rows {
            all.extend(r);
        }
        all
    }
}

/// A pixel's vector solid angle and exact solid angle: from the lat-long tables when given.
fn pixel_integrals(g: &Geometry, tables: Option<&LatLongTables>, x: usize, y: usize) -> ([f64; 3], f64) {
    match tables {
        Some(t) => t.pixel(x, y),
        None => gauss_vector(g, x, y),
    }
}

impl PixelSource {
    /// Level 0: one source per valid pixel, written row by row into preallocated arrays.
    fn pixels(
        g: &Geometry,
        image: &HdrImage,
        tables: Option<&LatLongTables>,
        rotation: glam::Mat3,
    ) -> PixelSource {
        let (w, h) = (g.width(), g.height());
        let n = w * h;
        let mut direction = vec![[0.0f32; 3]; n];
        let mut solid_angle = vec![0.0f32; n];
        let mut vector = vec![[0.0f32; 3]; n];
        let identity = rotation == glam::Mat3::IDENTITY;
        direction
            .par_chunks_mut(w)
            .zip(solid_angle.par_chunks_mut(w))
            .zip(vector.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, ((dir_row, omega_row), v_row))| {
                for x in 0..w {
                    if !g.is_valid(x, y) {
                        continue;
                    }
                    let (v, omega) = pixel_integrals(g, tables, x, y);
                    let mut v = glam::Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32);
                    if !identity {
                        v = rotation * v;
                    }
                    dir_row[x] = v.normalize_or_zero().to_array();
                    omega_row[x] = omega as f32;
                    v_row[x] = v.to_array();
                }
            });
        let keep: Vec<usize> = (0..n).filter(|&i| solid_angle[i] > 0.0).collect();
        let pick = |i: &usize| vector[*i];
        PixelSource {
            direction: keep.iter().map(|&i| direction[i]).collect(),
            solid_angle: keep.iter().map(|&i| solid_angle[i]).collect(),
            vector: [0, 1, 2].map(|c| keep.iter().map(|i| pick(i)[c]).collect()),
            radiance: keep.iter().map(|&i| image.pixels()[i]).collect(),
        }
    }
}

/// Row and column factors of the lat-long pixels' exact vector solid angles: the integral of
/// (sin φ sin θ, cos θ, −cos φ sin θ) sin θ dθ dφ over a pixel is
/// (A·(cos φ₀ − cos φ₁), B·(φ₁ − φ₀), −A·(sin φ₁ − sin φ₀)) with A = ∫ sin²θ dθ and
/// B = ∫ sin θ cos θ dθ over the row. Solid angles are the probe crate's.
pub(crate) struct LatLongTables {
    /// Per row: A, B, the row's pixel solid angle.
    rows: Vec<[f64; 3]>,
    /// Per column: cos φ₀ − cos φ₁, φ₁ − φ₀, sin φ₁ − sin φ₀.
    cols: Vec<[f64; 3]>,
}

impl LatLongTables {
    pub(crate) fn new(w: usize, h: usize) -> LatLongTables {
        use std::f64::consts::PI;
        let sin2 = |t: f64| 0.5 * (t - t.sin() * t.cos());
        let rows = (0..h)
            .map(|y| {
                let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
                let omega = latlong::row_solid_angle(y, w, h);
                [sin2(t1) - sin2(t0), 0.5 * (t1.sin().powi(2) - t0.sin().powi(2)), omega]
            })
            .collect();
        let cols = (0..w)
            .map(|x| {
                let (p0, p1) = (2.0 * PI * x as f64 / w as f64, 2.0 * PI * (x + 1) as f64 / w as f64);
                [p0.cos() - p1.cos(), p1 - p0, p1.sin() - p0.sin()]
            })
            .collect();
        LatLongTables { rows, cols }
    }

    pub(crate) fn pixel(&self, x: usize, y: usize) -> ([f64; 3], f64) {
        let [a, b, omega] = self.rows[y];
        let [c, dphi, s] = self.cols[x];
        ([a * c, b * dphi, -a * s], omega)
    }
}

/// Vector solid angle by 2×2 Gauss–Legendre over the pixel, with its exact solid angle.
fn gauss_vector(g: &relume_probe::Geometry, x: usize, y: usize) -> ([f64; 3], f64) {
    let mut v = [0.0f64; 3];
    for (dx, dy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let (px, py) = (x as f32 + 0.5 + dx * GAUSS_OFFSET, y as f32 + 0.5 + dy * GAUSS_OFFSET);
        if let Some((d, density)) = g.direction_and_density(px, py) {
            for c in 0..3 {
                v[c] += 0.25 * (d.vec()[c] * density) as f64;
            }
        }
    }
    (v, g.solid_angle(x, y))
}
