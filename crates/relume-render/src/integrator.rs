//! The camera integrator: rasterise the mesh once per sub-pixel sample, shade each hit with
//! ρ(uv)·E/π(n), and let misses see the probe.

use std::borrow::Cow;

use glam::{Vec2, Vec3};
use relume_prefilter::Irradiance;
use relume_probe::par::prelude::*;
use relume_probe::{Direction, HdrImage, Probe};
use relume_raster::{Mesh, NO_TRIANGLE, rasterize_camera};

use crate::camera::Camera;
use crate::film::Film;
use crate::sampler::pixel_offsets;
use crate::texture::MipMap;
use crate::{Error, ErrorKind, inside};

/// What the surface shows.
#[derive(Clone, Copy)]
pub enum Surface<'a> {
    /// A diffuse map relit: ρ(uv) · E/π(n).
    Relit {
        /// The albedo ρ.
        albedo: &'a MipMap,
        /// The new lighting.
        irradiance: &'a dyn Irradiance,
    },
    /// A texture shown as it is, lighting baked in (the paper's fig. 3(a)).
    Baked {
        /// The captured radiance texture.
        texture: &'a MipMap,
    },
}

/// What pixels that miss the mesh show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// The probe, seen through the camera.
    Probe,
    /// A constant colour (black: `[0; 3]`).
    Color([f32; 3]),
}

/// Film size, samples and background.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Sub-pixel samples per pixel.
    pub spp: usize,
    /// What misses show.
    pub background: Background,
}

/// The mip level per triangle: half the log2 of its texel area over its pixel area, where
/// `texels[t]` is the size of the texture triangle `t` reads.
fn triangle_lods(scene: &Scene, camera: &Camera, options: &RenderOptions) -> Vec<f32> {
    let mesh = scene.mesh.as_ref();
    let clip = camera.clip_from_world(options.width as f32 / options.height as f32);
    let (w, h) = (options.width as f32, options.height as f32);
    mesh.triangles
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            let mut screen = [Vec2::ZERO; 3];
            for k in 0..3 {
                let c = clip * mesh.positions[t[k] as usize].extend(1.0);
                if c.w <= 1e-9 {
                    return 0.0;
                }
                screen[k] = Vec2::new((c.x / c.w * 0.5 + 0.5) * w, (0.5 - c.y / c.w * 0.5) * h);
            }
            let pixels = ((screen[1] - screen[0]).perp_dot(screen[2] - screen[0]) * 0.5).abs();
            let uv = t.map(|k| mesh.uvs[k as usize]);
            let size = scene.texture_size(i as u32);
            let uv_area = ((uv[1] - uv[0]).perp_dot(uv[2] - uv[0]) * 0.5).abs() * size.x * size.y;
            if pixels <= 0.0 || uv_area <= 0.0 { 0.0 } else { (0.5 * (uv_area / pixels).log2()).max(0.0) }
        })
        .collect()
}

/// UVs further apart than this between neighbouring pixels straddle a seam, not a slope.
const SEAM: f32 = 0.25;

/// The mip level at pixel `i` from its neighbours' UVs (one-sided differences, whichever
/// neighbour also hit the mesh on the same side of any seam), or `None` without neighbours.
fn pixel_lod(uvs: &[Option<Vec2>], i: usize, w: usize, h: usize, size: Vec2) -> Option<f32> {
    let here = uvs[i]?;
    let (x, y) = (i % w, i / w);
    let step = |forward: Option<usize>, backward: Option<usize>| {
        let near = |j: Option<usize>| {
            j.and_then(|j| uvs[j]).map(|q| q - here).filter(|d| d.abs().max_element() < SEAM)
        };
        near(forward).or_else(|| near(backward).map(|d| -d))
    };
    let dx = step((x + 1 < w).then(|| i + 1), x.checked_sub(1).map(|_| i - 1))?;
    let dy = step((y + 1 < h).then(|| i + w), y.checked_sub(1).map(|_| i - w))?;
    let texels = (dx * size).length().max((dy * size).length());
    Some(if texels > 1.0 { texels.log2() } else { 0.0 })
}

/// Renders `mesh` through `camera`. `probe` is the lighting's probe, for the background.
///
/// Each of `spp` stratified sub-pixel offsets rasterises the mesh once with the raster crate's
/// camera rasteriser (depth buffer, perspective-correct barycentrics); a hit is shaded at its
/// interpolated UV and normal (irradiance once per pixel and triangle, at the first sample's
/// normal) with a trilinear, mip-mapped texture lookup whose level comes from
/// the UV differences to the neighbouring pixels (the triangle's mean footprint where a pixel
/// has no neighbour on the mesh). The background is
/// looked up once per pixel, at its centre: the probe is smooth at pixel scale.
pub fn render(
    mesh: &Mesh,
    camera: &Camera,
    surface: &Surface,
    probe: &Probe,
    options: &RenderOptions,
) -> Result<Film, Error> {
    render_parts(&[Part { mesh, surface: *surface }], camera, probe, options)
}

/// Renders the parts of one object through `camera`, each with its own surface, as [`render`]
/// renders one: a scan exported with a texture per page shows each page's faces with that
/// page's map. The parts hide one another as the faces of one mesh do.
pub fn render_parts(
    parts: &[Part],
    camera: &Camera,
    probe: &Probe,
    options: &RenderOptions,
) -> Result<Film, Error> {
    let (w, h) = (options.width, options.height);
    options.check()?;
    let scene = Scene::new(parts)?;
    let mesh = scene.mesh.as_ref();
    mesh.validate()?;
    check_camera(mesh, camera)?;
    let lods = triangle_lods(&scene, camera, options);
    let clip = camera.clip_from_world(w as f32 / h as f32);
    let mut accumulated =
        Accumulated { sum: vec![[0.0f32; 3]; w * h], hits: vec![0u32; w * h], shaded: vec![None; w * h] };
    for offset in pixel_offsets(options.spp) {
        let raster = rasterize_camera(mesh, clip, w, h, offset)?;
        shade_sample(&scene, &raster, &lods, &mut accumulated);
    }
    let spp = options.spp as f32;
    let Accumulated { sum, hits, .. } = accumulated;
    let pixels: Vec<[f32; 3]> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let missed = (options.spp as u32 - hits[i]) as f32;
            let background = if missed > 0.0 { background(options, camera, probe, i) } else { [0.0; 3] };
            [0, 1, 2].map(|c| (sum[i][c] + missed * background[c]) / spp)
        })
        .collect();
    let coverage = hits.iter().map(|n| *n as f32 / spp).collect();
    Ok(Film { image: HdrImage::new(w, h, pixels)?, coverage })
}

/// One part of what [`render_parts`] draws: its faces and what they show.
#[derive(Clone, Copy)]
pub struct Part<'a> {
    /// The faces.
    pub mesh: &'a Mesh,
    /// What they show.
    pub surface: Surface<'a>,
}

/// The parts as the one mesh the rasteriser draws, with the part each triangle came from.
struct Scene<'a> {
    mesh: Cow<'a, Mesh>,
    /// The first triangle of each part after the first, in the merged mesh.
    starts: Vec<u32>,
    surfaces: Vec<Surface<'a>>,
}

impl<'a> Scene<'a> {
    /// One part is drawn as it is; several are merged, their indices moved past the vertices
    /// of the parts before them.
    fn new(parts: &[Part<'a>]) -> Result<Scene<'a>, Error> {
        let surfaces = parts.iter().map(|p| p.surface).collect();
        let mesh = match parts {
            [] => return Err(Error::new("scene", ErrorKind::InvalidOption, "there are no parts to render")),
            [one] => Cow::Borrowed(one.mesh),
            many => Cow::Owned(merged(many)?),
        };
        let mut starts = Vec::new();
        let mut first = 0;
        for part in parts.iter().take(parts.len() - 1) {
            first += part.mesh.triangles.len() as u32;
            starts.push(first);
        }
        Ok(Scene { mesh, starts, surfaces })
    }

    /// What triangle `t` of the merged mesh shows.
    fn surface(&self, t: u32) -> &Surface<'a> {
        &self.surfaces[self.starts.partition_point(|s| *s <= t)]
    }

    /// The size in texels of the texture triangle `t` reads.
    fn texture_size(&self, t: u32) -> Vec2 {
        let (w, h) = match self.surface(t) {
            Surface::Relit { albedo, .. } => albedo.size(),
            Surface::Baked { texture } => texture.size(),
        };
        Vec2::new(w as f32, h as f32)
    }
}

/// The parts' faces as one mesh, or an error where they hold more vertices than 32-bit indices
/// reach.
fn merged(parts: &[Part]) -> Result<Mesh, Error> {
    let mut mesh = Mesh::default();
    for part in parts {
        let base = u32::try_from(mesh.positions.len())
            .ok()
            .filter(|b| b.checked_add(part.mesh.positions.len() as u32).is_some())
            .ok_or_else(|| {
                Error::new("scene", ErrorKind::TooLarge, "the parts hold more than 2^32 vertices")
            })?;
        mesh.positions.extend_from_slice(&part.mesh.positions);
        mesh.normals.extend_from_slice(&part.mesh.normals);
        mesh.uvs.extend_from_slice(&part.mesh.uvs);
        mesh.triangles.extend(part.mesh.triangles.iter().map(|t| t.map(|k| k + base)));
    }
    Ok(mesh)
}

/// The most sub-pixel samples: 32 × 32 strata.
pub const MAX_SPP: usize = 1024;

impl RenderOptions {
    /// Refuses an empty or huge film and sample counts outside 1..=1024, as [`render`] does:
    /// a caller may ask before the work that comes ahead of rendering.
    pub fn check(&self) -> Result<(), Error> {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || w.saturating_mul(h) > 1 << 26 {
            let detail = format!("{w}x{h} is empty or more than 2^26 pixels");
            return Err(Error::new("film size", ErrorKind::InvalidOption, detail));
        }
        if self.spp == 0 || self.spp > MAX_SPP {
            let detail = format!("{} is not in 1..={MAX_SPP}", self.spp);
            return Err(Error::new("samples per pixel", ErrorKind::InvalidOption, detail));
        }
        Ok(())
    }
}

/// Refuses a camera inside `mesh`, as [`render`] does, for a caller to ask before its other
/// work: from inside, the mesh's back faces fill the view.
pub fn check_camera(mesh: &Mesh, camera: &Camera) -> Result<(), Error> {
    if inside::contains(mesh, camera.eye()) {
        let detail = format!("the camera at {} is inside the mesh", camera.eye());
        return Err(Error::new("camera", ErrorKind::CameraInside, detail));
    }
    Ok(())
}

/// What the samples so far have added up, per pixel: radiance, hits, and the irradiance cached
/// for the last triangle seen.
struct Accumulated {
    sum: Vec<[f32; 3]>,
    hits: Vec<u32>,
    shaded: Vec<Option<(u32, [f32; 3])>>,
}

/// Shades one sample's camera raster into the accumulated pixels.
fn shade_sample(scene: &Scene, raster: &relume_raster::CameraRaster, lods: &[f32], acc: &mut Accumulated) {
    let mesh = scene.mesh.as_ref();
    let (w, h) = (raster.width, raster.height);
    let uvs: Vec<Option<Vec2>> = (0..w * h)
        .into_par_iter()
        .map(|i| {
            let id = raster.triangle[i];
            (id != NO_TRIANGLE).then(|| {
                let t = mesh.triangles[id as usize];
                let b = raster.barycentrics[i];
                t.iter().zip(b).fold(Vec2::ZERO, |a, (k, w)| a + mesh.uvs[*k as usize] * w)
            })
        })
        .collect();
    let pixels = acc.sum.par_iter_mut().zip(acc.hits.par_iter_mut()).zip(acc.shaded.par_iter_mut());
    pixels.enumerate().for_each(|(i, ((sum, hit), cache))| {
        let Some(uv) = uvs[i] else { return };
        let id = raster.triangle[i];
        let lod = pixel_lod(&uvs, i, w, h, scene.texture_size(id)).unwrap_or(lods[id as usize]);
        let value = match scene.surface(id) {
            Surface::Relit { albedo, irradiance } => {
                let rho = albedo.sample(uv.to_array(), lod);
                // Irradiance is smooth: once per pixel and triangle, as MSAA shades; the texture,
                // which is not, is read at every sample.
                let e = match *cache {
                    Some((cached, e)) if cached == id => e,
                    _ => {
                        let t = mesh.triangles[id as usize];
                        let b = raster.barycentrics[i];
                        let n =
                            t.iter().zip(b).fold(Vec3::ZERO, |a, (k, w)| a + mesh.normals[*k as usize] * w);
                        let e = Direction::new(n).map_or([0.0; 3], |n| irradiance.eval(n));
                        *cache = Some((id, e));
                        e
                    }
                };
                [rho[0] * e[0], rho[1] * e[1], rho[2] * e[2]]
            }
            Surface::Baked { texture } => texture.sample(uv.to_array(), lod),
        };
        for c in 0..3 {
            sum[c] += value[c];
        }
        *hit += 1;
    });
}

/// What a pixel that misses the mesh shows, looked up once at its centre.
fn background(options: &RenderOptions, camera: &Camera, probe: &Probe, i: usize) -> [f32; 3] {
    let (w, h) = (options.width, options.height);
    match options.background {
        Background::Probe => {
            let (x, y) = ((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            probe.radiance(camera.ray_direction(x, y, w, h))
        }
        Background::Color(c) => c,
    }
}
