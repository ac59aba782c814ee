//! A probe: an image, its mapping, and where it sits in the world.

use crate::par::prelude::*;

use crate::direction::{Direction, Rotation};
use crate::error::Result;
use crate::image::HdrImage;
use crate::mapping::{Geometry, Mapping};

/// The lat-long orientation presets, each a fixed rotation of the OpenEXR convention.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LatLongConvention {
    /// OpenEXR and Mitsuba: centre +Z, u = 0.25 toward +X, top +Y.
    #[default]
    OpenExr,
    /// Blender, Z-up, centre toward Blender's +X, read into relume's Y-up world
    /// (Blender (x, y, z) = relume (x, −z, y)): centre +X, u = 0.25 toward −Z.
    Blender,
    /// three.js, Y-up, centre toward +X, u = 0.25 toward −Z.
    ThreeJs,
}

impl LatLongConvention {
    /// Its name, as the CLI's `--convention` and relume's EXR attribute write it.
    pub fn name(self) -> &'static str {
        match self {
            LatLongConvention::OpenExr => "openexr",
            LatLongConvention::Blender => "blender",
            LatLongConvention::ThreeJs => "threejs",
        }
    }

    /// The convention [`LatLongConvention::name`] names.
    pub fn from_name(name: &str) -> Option<LatLongConvention> {
        [LatLongConvention::OpenExr, LatLongConvention::Blender, LatLongConvention::ThreeJs]
            .into_iter()
            .find(|c| c.name() == name)
    }

    /// The rotation from this convention's map frame to relume's world frame.
    pub fn rotation(self) -> Rotation {
        match self {
            LatLongConvention::OpenExr => Rotation::IDENTITY,
            // Both move the centre from +Z to +X: a quarter turn about +Y.
            LatLongConvention::Blender | LatLongConvention::ThreeJs => Rotation::yaw_degrees(90.0),
        }
    }
}

/// A light probe: radiance for every world direction.
#[derive(Clone, Debug)]
pub struct Probe {
    image: HdrImage,
    geometry: Geometry,
    world_from_probe: Rotation,
}

/// What `relume probe info` reports, over the valid pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeStats {
    /// Valid pixels.
    pub valid_pixels: usize,
    /// Per-channel minimum over finite pixels.
    pub min: [f64; 3],
    /// Per-channel maximum over finite pixels.
    pub max: [f64; 3],
    /// Plain per-channel mean over finite pixels.
    pub mean: [f64; 3],
    /// ∫ L dΩ per channel, with exact pixel solid angles.
    pub power: [f64; 3],
    /// The world direction of the pixel with the largest luminance.
    pub brightest_direction: Direction,
    /// Pixels with a NaN channel.
    pub nan: usize,
    /// Pixels with an infinite channel.
    pub inf: usize,
    /// Pixels with a negative channel.
    pub negative: usize,
    /// The most negative channel value over valid pixels (0 when none is negative).
    pub most_negative: f64,
    /// Per channel, the power of the negative values over the power of the positive ones:
    /// Σ −L Ω over L < 0, divided by Σ L Ω over L > 0. Lossy compression leaves small
    /// negative lobes beside bright sources; a real capture keeps this far under 1%.
    pub negative_share: [f64; 3],
}

/// The most sub-samples per axis of one output texel: reached only where the source's texels
/// shrink to nothing, as at a lat-long pole.
const MAX_SUBSAMPLES: usize = 64;

/// Rec.709 luminance.
#[inline]
pub fn luminance(p: [f32; 3]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

impl Probe {
    /// A probe from an image in `mapping`, rotated into the world by `world_from_probe`.
    pub fn new(image: HdrImage, mapping: Mapping, world_from_probe: Rotation) -> Result<Probe> {
        let geometry = Geometry::new(mapping, image.width(), image.height())?;
        Ok(Probe { image, geometry, world_from_probe })
    }

    /// The pixels.
    pub fn image(&self) -> &HdrImage {
        &self.image
    }
    /// Takes the image out.
    pub fn into_image(self) -> HdrImage {
        self.image
    }
    /// The mapping at this size.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }
    /// The mapping.
    pub fn mapping(&self) -> Mapping {
        self.geometry.mapping()
    }
    /// The rotation from the image's frame to the world.
    pub fn world_from_probe(&self) -> Rotation {
        self.world_from_probe
    }

    /// The world direction through pixel `(x, y)`'s centre, or `None` if it is invalid.
    pub fn pixel_direction(&self, x: usize, y: usize) -> Option<Direction> {
        self.geometry.pixel_direction(x, y).map(|d| d.rotated(&self.world_from_probe))
    }

    /// Bilinear, seam-aware radiance arriving from world direction `wi`.
    pub fn radiance(&self, wi: Direction) -> [f32; 3] {
        self.geometry.sample(&self.image, wi.rotated(&self.world_from_probe.inverse()))
    }

    /// How far the probe's radiance from world direction `wi` can be trusted, in [0, 1].
    pub fn reliability(&self, wi: Direction) -> f32 {
        self.geometry.reliability(wi.rotated(&self.world_from_probe.inverse()))
    }

    /// Statistics over the valid pixels.
    pub fn stats(&self) -> ProbeStats {
        let g = &self.geometry;
        let w = g.width();
        let mut s = ProbeStats {
            valid_pixels: 0,
            min: [f64::INFINITY; 3],
            max: [f64::NEG_INFINITY; 3],
            mean: [0.0; 3],
            power: [0.0; 3],
            brightest_direction: Direction::Y,
            nan: 0,
            inf: 0,
            negative: 0,
            most_negative: 0.0,
            negative_share: [0.0; 3],
        };
        let (mut positive, mut negative) = ([0.0f64; 3], [0.0f64; 3]);
        let mut finite = 0usize;
        let mut brightest = (f32::NEG_INFINITY, 0usize);
        // One solid angle a lat-long row, one face's for a cube: one a pixel was most of the
        // time it took to read a probe.
        let omegas = g.shared_solid_angles();
        for (i, p) in self.image.pixels().iter().enumerate() {
            let (x, y) = (i % w, i / w);
            if !g.is_valid(x, y) {
                continue;
            }
            s.valid_pixels += 1;
            if p.iter().any(|c| c.is_nan()) {
                s.nan += 1;
                continue;
            }
            if p.iter().any(|c| c.is_infinite()) {
                s.inf += 1;
                continue;
            }
            if p.iter().any(|&c| c < 0.0) {
                s.negative += 1;
            }
            finite += 1;
            let omega = omegas.at(x, y);
            for c in 0..3 {
                let v = p[c] as f64;
                s.min[c] = s.min[c].min(v);
                s.max[c] = s.max[c].max(v);
                s.mean[c] += v;
                s.power[c] += v * omega;
                if v < 0.0 {
                    negative[c] -= v * omega;
                    s.most_negative = s.most_negative.min(v);
                } else {
                    positive[c] += v * omega;
                }
            }
            let lum = luminance(*p);
            if lum > brightest.0 {
                brightest = (lum, i);
            }
        }
        s.negative_share = [0, 1, 2].map(|c| if positive[c] > 0.0 { negative[c] / positive[c] } else { 0.0 });
        if finite == 0 {
            s.min = [0.0; 3];
            s.max = [0.0; 3];
        } else {
            s.mean = s.mean.map(|m| m / finite as f64);
        }
        if let Some(d) = self.pixel_direction(brightest.1 % w, brightest.1 / w) {
            s.brightest_direction = d;
        }
        s
    }

    /// The size in `mapping` that keeps about this probe's angular resolution: as many valid
    /// pixels as it has, shaped for the mapping.
    pub fn natural_size(&self, mapping: Mapping) -> (usize, usize) {
        let valid = self.geometry.validity_mask().iter().filter(|v| **v).count() as f64;
        let n = match mapping {
            Mapping::LatLong => (2.0 * valid).sqrt(),
            Mapping::MirrorBall | Mapping::Angular => (valid * 4.0 / std::f64::consts::PI).sqrt(),
            Mapping::CubeStrip
            | Mapping::CubeFaces
            | Mapping::CubeRow
            | Mapping::CubeCrossH
            | Mapping::CubeCrossV => (valid / 6.0).sqrt(),
        };
        mapping.size_for((n.round() as usize).max(2))
    }

    /// This probe resampled into `mapping` at `width × height`, placed in the world by
    /// `world_from_out`.
    ///
    /// Area-correct: each output texel averages n × n stratified sub-samples of its footprint,
    /// weighted by their solid angle, with n chosen so the sub-samples are no coarser than the
    /// source texels there. Shrinking thus integrates every source texel under the footprint;
    /// growing is plain bilinear.
    pub fn resample(
        &self,
        mapping: Mapping,
        width: usize,
        height: usize,
        world_from_out: Rotation,
    ) -> Result<Probe> {
        let out = Geometry::new(mapping, width, height)?;
        let src = &self.geometry;
        // A rotation from the output frame straight to the source image frame.
        let src_from_out = self.world_from_probe.inverse().after(world_from_out);
        let same_frame = src_from_out.is_identity();
        let mut pixels = vec![[0.0f32; 3]; width * height];
        pixels.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
            for (x, px) in row.iter_mut().enumerate() {
                let Some((centre, out_density)) = out.direction_and_density(x as f32 + 0.5, y as f32 + 0.5)
                else {
                    continue;
                };
                let centre = if same_frame { centre } else { centre.rotated(&src_from_out) };
                // n sub-samples per axis, spaced at most 1.25 source texels apart: a bilinear
                // tap spans two texels, and a wider spacing loses power on a small sun (0.77% at
                // 1.3 on venice_sunset into a 512² ball, measured).
                let ratio = out_density / src.density_toward(centre).max(1e-30);
                let n = ((ratio.sqrt() - 0.25).ceil() as usize).clamp(1, MAX_SUBSAMPLES);
                if n == 1 {
                    *px = src.sample(&self.image, centre);
                    continue;
                }
                let mut acc = [0.0f64; 3];
                let mut wsum = 0.0f64;
                for (d, wt) in out.sub_pixel_directions(x, y, n).into_iter().flatten() {
                    let d = if same_frame { d } else { d.rotated(&src_from_out) };
                    let v = src.sample(&self.image, d);
                    for c in 0..3 {
                        acc[c] += wt as f64 * v[c] as f64;
                    }
                    wsum += wt as f64;
                }
                if wsum > 0.0 {
                    *px = acc.map(|a| (a / wsum) as f32);
                }
            }
        });
        Probe::new(crate::image::HdrImage::new(width, height, pixels)?, mapping, world_from_out)
    }
}
