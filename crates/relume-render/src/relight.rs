//! Texture-space relighting: every covered texel's L' = ρ·E/π(n) + Le under the new probe.

use relume_prefilter::{Irradiance, Rgb};
use relume_probe::par::prelude::*;
use relume_probe::{Direction, HdrImage};
use relume_raster::UvRaster;

use crate::{Error, ErrorKind};

/// The light on each texel: the probe's irradiance, and per texel the E/π the mesh blocks and
/// the E/π it throws on itself (`None`: the paper's model).
pub type TexelLight<'a> = (&'a dyn Irradiance, Option<&'a [Rgb<f32>]>, Option<&'a [Rgb<f32>]>);

/// The relit radiance texture of a diffuse map `albedo` (the raster's size) under
/// `irradiance`, less the light `blocked` the mesh takes from each texel by shading itself,
/// plus the light `indirect` it throws on each texel (both E/π per texel, from
/// `relume-visibility`; `None` is the paper's model), plus the optional emission `emission`,
/// grown `gutter` texels into the background. Texels no triangle covers stay black.
pub fn relight_texture(
    raster: &UvRaster,
    albedo: &HdrImage,
    emission: Option<&HdrImage>,
    (irradiance, blocked, indirect): TexelLight,
    gutter: usize,
) -> Result<HdrImage, Error> {
    let (w, h) = (raster.width, raster.height);
    for (what, light) in [("the blocked light", blocked), ("the indirect light", indirect)] {
        if let Some(b) = light
            && b.len() != w * h
        {
            let detail = format!("{} texels, but the texture raster is {w}x{h}", b.len());
            return Err(Error::new(what, ErrorKind::SizeMismatch, detail));
        }
    }
    for (what, img) in [("albedo", Some(albedo)), ("emission", emission)] {
        if let Some(img) = img
            && (img.width(), img.height()) != (w, h)
        {
            return Err(Error::new(
                format!("the {what}"),
                ErrorKind::SizeMismatch,
                format!("{}x{}, but the texture raster is {w}x{h}", img.width(), img.height()),
            ));
        }
    }
    let mut out = vec![[0.0f32; 3]; w * h];
    let mut filled: Vec<bool> = (0..raster.texels()).map(|i| raster.is_covered(i)).collect();
    out.par_iter_mut().enumerate().for_each(|(i, px)| {
        if !raster.is_covered(i) {
            return;
        }
        let rho = albedo.pixels()[i];
        let le = emission.map_or([0.0; 3], |e| e.pixels()[i]);
        let mut e =
            Direction::new(glam::Vec3::from(raster.normal[i])).map_or([0.0; 3], |n| irradiance.eval(n));
        if let Some(blocked) = blocked {
            e = [0, 1, 2].map(|c| (e[c] - blocked[i][c]).max(0.0));
        }
        if let Some(indirect) = indirect {
            e = [0, 1, 2].map(|c| e[c] + indirect[i][c]);
        }
        *px = [0, 1, 2].map(|c| rho[c] * e[c] + le[c]);
    });
    relume_raster::dilate(&mut out, &mut filled, w, h, gutter, relume_raster::dilate::mean_rgb);
    HdrImage::new(w, h, out)
}
