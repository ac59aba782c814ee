//! Light probes for relume: read, write, map and resample HDR environment images.
//!
//! A probe is an [`HdrImage`] of linear radiance, a [`Mapping`] that says which direction each
//! pixel sees, and a [`Rotation`] that places it in relume's world (right-handed, +Y up). The
//! crate reads Radiance `.hdr`, OpenEXR, PFM, sRGB PNG/JPEG and TIFF (a float TIFF as linear),
//! and knows the lat-long, mirror-ball, angular and cube layouts.
//!
//! **Key design decision:** every mapping answers the same geometric questions through one
//! [`Geometry`] value — direction ↔ pixel, the *exact* solid angle of each pixel, a validity
//! mask and seam-aware bilinear sampling — so conversion, statistics and the prefilters built
//! on top never special-case a layout. Conventions are fixed once, in `docs/conventions.md`.
//!
//! `cargo run -p relume-probe --example mirror_ball` reads a probe (or makes a sky), converts it to a mirror ball and back, and prints the power each step keeps.
//!
//! ```
//! use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
//!
//! // A constant lat-long probe of radiance 2 has power 4π·2 per channel.
//! let probe = Probe::new(HdrImage::filled(64, 32, [2.0; 3]), Mapping::LatLong, Rotation::IDENTITY)?;
//! let power = probe.stats().power[0];
//! assert!((power - 8.0 * std::f64::consts::PI).abs() < 1e-9);
//!
//! // Converting to a mirror ball keeps it constant.
//! let ball = probe.resample(Mapping::MirrorBall, 32, 32, Rotation::IDENTITY)?;
//! assert!((ball.radiance(Direction::Z)[1] - 2.0).abs() < 1e-5);
//! # Ok::<(), relume_probe::Error>(())
//! ```

pub mod color;
mod direction;
mod error;
mod image;
pub mod io;
pub mod mapping;
pub mod par;
mod probe;

pub use crate::direction::{Direction, Rotation};
pub use crate::error::{Error, ErrorKind, Result};
pub use crate::image::{BadPixels, HdrImage};
pub use crate::mapping::{FacePixel, Geometry, Mapping};
pub use crate::probe::{LatLongConvention, Probe, ProbeStats, luminance};
