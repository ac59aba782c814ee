//! The diffuse map: albedo ρ from a captured radiance texture, the paper's eq. 2 solved per
//! texel. The texture holds L = (ρ/π)·E(n) + Le, so ρ = (L − Le) / (E/π) at each texel's normal.
//!
//! **Key design decision:** the solver never divides blindly. Every covered texel gets a
//! [`TexelStatus`] — valid, below the irradiance floor, clipped, or without a normal — and a
//! confidence in [0, 1]. Only valid texels are divided; the others are filled afterwards from
//! their neighbours ([`fill`], push-pull) and keep confidence 0, so a caller can always tell
//! measured albedo from interpolated albedo.
//!
//! `cargo run -p relume-albedo --example delight` captures a striped sphere under a sky and solves for its diffuse map.
//!
//! ```
//! use relume_albedo::{Captured, SolveOptions, solve};
//! use relume_prefilter::{Method, build};
//! use relume_probe::{HdrImage, Mapping, Probe, Rotation};
//! use relume_raster::{RasterOptions, rasterize, uv_sphere};
//!
//! // A sphere of albedo 0.5 under a constant sky of radiance 2 reflects L = 0.5 · 2 everywhere.
//! let probe = Probe::new(HdrImage::filled(32, 16, [2.0; 3]), Mapping::LatLong, Rotation::IDENTITY)?;
//! let irradiance = build(&probe, &Method::Exact { level: 0 })?;
//! let raster = rasterize(&uv_sphere(16, 32), &RasterOptions { gutter: 0, ..RasterOptions::new(64, 32) })?;
//! let radiance = HdrImage::filled(64, 32, [1.0; 3]);
//! let captured = Captured { radiance: &radiance, emission: None, clipped: None };
//! let solution = solve(raster, &captured, irradiance.as_ref(), &probe, &SolveOptions::default())?;
//! // Within the quadrature's error: 512 probe pixels cut by each texel's horizon.
//! assert!((solution.stats.mean[0] - 0.5).abs() < 5e-3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod fill;
mod solve;

pub use crate::fill::{Fill, dilate_gutter, fill, push_pull};
pub use crate::solve::{
    AboveOne, AlbedoStats, Calibration, Captured, Counts, DEFAULT_FLOOR, Indirect, KeepIrradiance,
    RIM_RELIABILITY, Solution, SolveOptions, TexelStatus, classify, solve, statistics,
};

/// The error every relume library returns: what it is about, a kind to match on, the facts.
pub use relume_probe::{Error, ErrorKind};
