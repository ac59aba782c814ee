//! Relighting: an object's diffuse map under a new probe, the paper's fig. 2(c) and fig. 3.
//! In texture space ([`relight_texture`]: L' = ρ·E/π(n) per texel) and through a camera
//! ([`render`]: anti-aliased, mip-mapped, with the probe as background).
//!
//! **Key design decision:** no second rasteriser. Camera views rasterise the mesh with the
//! raster crate's camera rasteriser — the same fixed-point setup and fill rule as the UV
//! rasteriser — once per stratified sub-pixel sample, and shade each hit exactly as the texture-
//! space relight does, so the two paths can only differ by filtering. The parts are separate, as
//! in pbrt: [`Camera`], the sampler ([`pixel_offsets`]), the texture ([`MipMap`]), the
//! integrator ([`render`]) and the [`Film`].
//!
//! `cargo run -p relume-render --example relight` relights a sphere under a studio probe and prints it as ASCII.
//!
//! ```
//! use glam::Vec3;
//! use relume_prefilter::{Method, build};
//! use relume_probe::{HdrImage, Mapping, Probe, Rotation};
//! use relume_render::{Background, Camera, MipMap, RenderOptions, Surface, render};
//!
//! // A sphere of albedo 0.5 under a constant sky of radiance 2 shows 0.5 · 2 = 1 everywhere.
//! let probe = Probe::new(HdrImage::filled(32, 16, [2.0; 3]), Mapping::LatLong, Rotation::IDENTITY)?;
//! let irradiance = build(&probe, &Method::Sh { order: 2, window: Default::default() })?;
//! let albedo = MipMap::new(&HdrImage::filled(8, 8, [0.5; 3]));
//! let mesh = relume_raster::uv_sphere(16, 32);
//! let camera = Camera::look_at(Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, Vec3::Y, 40.0)?;
//! let options = RenderOptions { width: 32, height: 32, spp: 1, background: Background::Color([0.0; 3]) };
//! let film = render(&mesh, &camera, &Surface::Relit { albedo: &albedo, irradiance: irradiance.as_ref() }, &probe, &options)?;
//! assert!((film.image.get(16, 16)[0] - 1.0).abs() < 1e-3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod camera;
mod film;
mod inside;
mod integrator;
mod relight;
mod sampler;
mod texture;

pub use crate::camera::{Aim, Camera, front_of};
pub use crate::film::Film;
pub use crate::inside::contains;
pub use crate::integrator::{
    Background, MAX_SPP, Part, RenderOptions, Surface, check_camera, render, render_parts,
};
pub use crate::relight::{TexelLight, relight_texture};
pub use crate::sampler::pixel_offsets;
pub use crate::texture::MipMap;

/// The error every relume library returns: what it is about, a kind to match on, the facts.
pub use relume_probe::{Error, ErrorKind};
