//! The directions visibility tests, with the light each carries: a probe's compact sources
//! in small groups (shadow rays over their extent, so penumbrae stay sharp) and the smooth
//! remainder in coarse cells of the probe. Each sample holds the exact first moment of its
//! radiance, M_c = Σ L_c V over its pixels with V the vector solid angle, so that
//! max(0, n·M_c) is its exact share of E_c(n) while it lies above the horizon of n.

use glam::Vec3;
use relume_prefilter::samples::PixelSource;
use relume_prefilter::{HybridParams, split};
use relume_probe::{HdrImage, Mapping, Probe, Rotation};

use crate::Error;

/// Directions with their radiance moments, structure-of-arrays.
#[derive(Clone, Debug, Default)]
pub struct Lights {
    /// The unit direction a sample's ray takes: its solid-angle-weighted mean direction.
    pub directions: Vec<Vec3>,
    /// Per channel, Σ L_c V over the sample's pixels.
    pub moments: Vec<[Vec3; 3]>,
    /// How many of the samples, from the start, belong to compact sources.
    pub compact: usize,
}

/// Shadow rays per compact source: an 8 × 8 grid over its extent.
const GROUPS_PER_SIDE: usize = 8;

/// Cells the remainder is averaged into, at most: enough for the soft shadows of a sky.
pub const REMAINDER_CELLS: usize = 512;

impl Lights {
    /// The samples of `probe`: its compact sources (the hybrid method's, with its default
    /// threshold), then its remainder averaged into at most [`REMAINDER_CELLS`] cells.
    pub fn from_probe(probe: &Probe) -> Result<Lights, Error> {
        let parts = split(probe, &HybridParams::default())?;
        let mut lights = Lights::default();
        for source in &parts.sources {
            lights.push_grouped(source);
        }
        lights.compact = lights.directions.len();
        lights.push_each(&coarse(&parts.remainder(probe)?)?);
        Ok(lights)
    }

    /// A white sky of radiance 1 in [`REMAINDER_CELLS`] cells: what ambient occlusion and bent
    /// normals are measured under.
    pub fn uniform() -> Result<Lights, Error> {
        Lights::uniform_at(32)
    }

    /// A white sky of radiance 1 in the `width` × `width`/2 pixel cells of a lat-long map.
    pub fn uniform_at(width: usize) -> Result<Lights, Error> {
        let sky =
            Probe::new(HdrImage::filled(width, width / 2, [1.0; 3]), Mapping::LatLong, Rotation::IDENTITY)?;
        let mut lights = Lights::default();
        lights.push_each(&PixelSource::from_probe(&sky, 0)?);
        Ok(lights)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.directions.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.directions.is_empty()
    }

    /// One sample per source.
    fn push_each(&mut self, source: &PixelSource) {
        for i in 0..source.len() {
            let v = Vec3::new(source.vector[0][i], source.vector[1][i], source.vector[2][i]);
            let Some(d) = v.try_normalize() else { continue };
            let l = source.radiance[i];
            self.directions.push(d);
            self.moments.push([v * l[0], v * l[1], v * l[2]]);
        }
    }

    /// A compact source's sub-pixels gathered into a grid of groups across its extent, seen
    /// from its mean direction.
    fn push_grouped(&mut self, source: &PixelSource) {
        let vector = |i: usize| Vec3::new(source.vector[0][i], source.vector[1][i], source.vector[2][i]);
        let axis = (0..source.len()).map(vector).sum::<Vec3>().normalize_or(Vec3::Y);
        let (u, v) = axis.any_orthonormal_pair();
        let coordinates: Vec<(f32, f32)> = (0..source.len())
            .map(|i| {
                let d = vector(i).normalize_or(axis);
                (d.dot(u), d.dot(v))
            })
            .collect();
        let range = |f: fn(&(f32, f32)) -> f32| {
            coordinates
                .iter()
                .map(f)
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)))
        };
        let ((u0, u1), (v0, v1)) = (range(|c| c.0), range(|c| c.1));
        let cell = |x: f32, lo: f32, hi: f32| {
            (((x - lo) / (hi - lo).max(f32::MIN_POSITIVE)) * GROUPS_PER_SIDE as f32)
                .clamp(0.0, GROUPS_PER_SIDE as f32 - 1.0) as usize
        };
        let mut groups = vec![(Vec3::ZERO, [Vec3::ZERO; 3]); GROUPS_PER_SIDE * GROUPS_PER_SIDE];
        for (i, &(a, b)) in coordinates.iter().enumerate() {
            let group = &mut groups[cell(b, v0, v1) * GROUPS_PER_SIDE + cell(a, u0, u1)];
            let (l, vi) = (source.radiance[i], vector(i));
            group.0 += vi;
            for c in 0..3 {
                group.1[c] += vi * l[c];
            }
        }
        for (v, m) in groups {
            if let Some(d) = v.try_normalize() {
                self.directions.push(d);
                self.moments.push(m);
            }
        }
    }
}

/// The remainder averaged into at most [`REMAINDER_CELLS`] sources: the finest level of
/// 2^k × 2^k blocks that fits (cube faces allow only levels that divide them).
fn coarse(probe: &Probe) -> Result<PixelSource, Error> {
    let pixels = probe.image().width() * probe.image().height();
    let mut level = 0u32;
    while (pixels >> (2 * level)) > REMAINDER_CELLS && level < relume_prefilter::samples::MAX_LEVEL {
        level += 1;
    }
    PixelSource::from_probe(probe, relume_prefilter::auto::readable_level(probe, level))
}
