//! The helper maps engines and other de-lighting tools ask for, from the mesh itself: ambient
//! occlusion (the cosine-weighted share of the hemisphere that escapes) and the bent normal
//! (the cosine-weighted mean of the directions that escape).

use glam::Vec3;
use relume_probe::par::prelude::*;
use relume_raster::UvRaster;

use crate::{Lights, Occluders};

/// Per-texel ambient occlusion and bent normals; 0 and the zero vector where uncovered.
#[derive(Clone, Debug)]
pub struct AmbientMaps {
    /// The visible share of the cosine-weighted hemisphere of the shading normal, in [0, 1].
    pub occlusion: Vec<f32>,
    /// The unit cosine-weighted mean of the escaping directions; the shading normal where
    /// everything escapes, zero where nothing does.
    pub bent_normal: Vec<[f32; 3]>,
    /// Rays cast.
    pub rays: u64,
}

/// Ambient occlusion and bent normals of every covered texel, under [`Lights::uniform`] cells.
/// Unlike [`crate::texel_visibility`] this traces every direction above the face plane: the
/// bent normal needs the open ones too.
///
/// # Panics
/// If `raster` was made without positions ([`relume_raster::Positions::Skip`]).
pub fn ambient_maps(occluders: &Occluders, raster: &UvRaster, lights: &Lights) -> AmbientMaps {
    let per_texel: Vec<(f32, [f32; 3], u64)> = (0..raster.texels())
        .into_par_iter()
        .with_min_len(64)
        .map(|i| {
            let n = Vec3::from(raster.normal[i]).normalize_or_zero();
            let Some(face) = raster.triangle(i).filter(|_| n != Vec3::ZERO) else {
                return (0.0, [0.0; 3], 0);
            };
            let (g, point) = (occluders.normal(face), Vec3::from(raster.position[i]));
            let (mut seen, mut all, mut bent, mut rays) = (0.0f32, 0.0f32, Vec3::ZERO, 0u64);
            for (d, m) in lights.directions.iter().zip(&lights.moments) {
                // Radiance 1: every channel's moment is the vector solid angle.
                let share = n.dot(m[1]).max(0.0);
                if share == 0.0 {
                    continue;
                }
                all += share;
                if g.dot(*d) <= 0.0 {
                    continue;
                }
                rays += 1;
                if occluders.escapes(point, g, *d) {
                    seen += share;
                    bent += *d * share;
                }
            }
            let occlusion = if all > 0.0 { (seen / all).min(1.0) } else { 0.0 };
            (occlusion, bent.normalize_or_zero().to_array(), rays)
        })
        .collect();
    AmbientMaps {
        occlusion: per_texel.iter().map(|t| t.0).collect(),
        bent_normal: per_texel.iter().map(|t| t.1).collect(),
        rays: per_texel.iter().map(|t| t.2).sum(),
    }
}
