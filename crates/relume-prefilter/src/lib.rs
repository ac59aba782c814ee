//! Diffuse irradiance from light probes: E(n) = ∫ L(l) max(0, n·l) dl, the paper's eq. 1.
//!
//! Every method implements [`Irradiance`], which returns E/π — the radiance of a white
//! Lambertian surface — for any [`Direction`], one at a time or in parallel batches:
//!
//! - [`ExactIrradiance`]: quadrature over every pixel with its exact solid angle; the reference.
//! - [`ShIrradiance`]: projection to spherical harmonics and Ramamoorthi–Hanrahan's convolution.
//! - [`McIrradiance`]: stratified, deterministic Monte Carlo, optionally with luminance
//!   importance sampling (MIS) and filtered lookups.
//! - [`HybridIrradiance`]: the brightest compact sources integrated exactly, the smooth rest in SH.
//! - [`TableIrradiance`]: exact quadrature tabulated on a small cube map and read bilinearly,
//!   for textures with far more normals than the table has texels.
//!
//! **Key design decision:** accuracy is measured, not assumed. [`metrics::measure`] compares any
//! evaluator with the exact one on a validation set of directions, with the metrics defined once
//! in `docs/methods.md`, and [`auto::choose`] uses it to pick the cheapest method that meets a
//! tolerance for *this* probe and *these* normals.
//!
//! `cargo run -p relume-prefilter --example sh_irradiance` projects a probe to nine SH coefficients and measures their irradiance against exact quadrature.
//!
//! ```
//! use relume_prefilter::{Irradiance, Method, build};
//! use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
//!
//! // A constant probe of radiance L gives E/π = L for every normal.
//! let probe = Probe::new(HdrImage::filled(64, 32, [0.5; 3]), Mapping::LatLong, Rotation::IDENTITY)?;
//! let irradiance = build(&probe, &Method::Sh { order: 2, window: Default::default() })?;
//! assert!((irradiance.eval(Direction::Y)[0] - 0.5).abs() < 1e-4);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod auto;
mod exact;
mod hybrid;
mod mc;
pub mod metrics;
pub mod samples;
pub mod sh;
mod share;
mod table;

use relume_probe::par::prelude::*;
use relume_probe::{Direction, HdrImage, Mapping, Probe};

pub use crate::exact::ExactIrradiance;
pub use crate::hybrid::{
    HybridIrradiance, HybridParams, Remainder, RowLight, SourceInfo, Split, split, split_lit,
};
pub use crate::mc::{MAX_SAMPLES as MAX_MC_SAMPLES, McIrradiance, McLookup, McParams, McSampling};
pub use crate::sh::{ShIrradiance, Window};
pub use crate::share::{share_of, unreliable_part};
pub use crate::table::{FACES as TABLE_FACES, TableIrradiance};

/// An RGB triple.
pub type Rgb<T> = [T; 3];

/// The error every relume library returns: what it is about, a kind to match on, the facts.
pub use relume_probe::{Error, ErrorKind};

/// An irradiance evaluator: E/π for a surface normal.
pub trait Irradiance: Send + Sync {
    /// E/π at normal `n`, per channel, never negative.
    fn eval(&self, n: Direction) -> Rgb<f32>;

    /// E/π for many normals, in parallel; the result is independent of the thread count.
    fn eval_batch(&self, normals: &[Direction]) -> Vec<Rgb<f32>> {
        normals.par_iter().with_min_len(64).map(|n| self.eval(*n)).collect()
    }

    /// How many evaluations had to clamp a negative value to 0 (spherical harmonics ring).
    fn clamp_count(&self) -> u64 {
        0
    }

    /// The unclamped series' negative part over `directions`, for methods that can go negative.
    fn negativity(&self, _directions: &[Direction]) -> Option<sh::Negativity> {
        None
    }

    /// The compact sources a method extracted and integrates exactly, most powerful first.
    fn sources(&self) -> &[SourceInfo] {
        &[]
    }
}

/// A prefiltering method and its parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum Method {
    /// Brute-force quadrature after averaging the probe down by 2^level.
    Exact {
        /// 0 for every pixel.
        level: u32,
    },
    /// Spherical harmonics of the given order.
    Sh {
        /// Truncation order L.
        order: usize,
        /// Taper against ringing.
        window: Window,
    },
    /// Monte Carlo.
    Mc(McParams),
    /// Exact compact sources plus SH for the rest.
    Hybrid(HybridParams),
    /// Exact quadrature at `level`, tabulated on a cube map with `face × face` texels per face.
    Table {
        /// The exact quadrature's level.
        level: u32,
        /// Texels along a cube face.
        face: usize,
    },
}

impl Method {
    /// The method's family name: `exact`, `sh`, `mc` or `hybrid`.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Exact { .. } => "exact",
            Method::Sh { .. } => "sh",
            Method::Mc(_) => "mc",
            Method::Hybrid(_) => "hybrid",
            Method::Table { .. } => "table",
        }
    }

    /// The parameters, as `(name, value)` pairs for reports.
    pub fn params(&self) -> Vec<(&'static str, String)> {
        match self {
            Method::Exact { level } => vec![("level", level.to_string())],
            Method::Sh { order, window } => {
                vec![("order", order.to_string()), ("window", window.name().into())]
            }
            Method::Mc(p) => vec![
                ("samples", p.samples.to_string()),
                ("sampling", p.sampling.name().into()),
                ("lookup", p.lookup.name().into()),
            ],
            Method::Hybrid(p) => vec![
                ("remainder", p.remainder.label()),
                ("max_sources", p.max_sources.to_string()),
                ("threshold", format!("{}", p.threshold)),
            ],
            Method::Table { level, face } => vec![("level", level.to_string()), ("face", face.to_string())],
        }
    }

    /// A one-line description such as `sh order=2 window=none`.
    pub fn label(&self) -> String {
        let params: Vec<String> = self.params().iter().map(|(k, v)| format!("{k}={v}")).collect();
        format!("{} {}", self.name(), params.join(" "))
    }
}

/// Builds the evaluator for `method` on `probe`.
pub fn build(probe: &Probe, method: &Method) -> Result<Box<dyn Irradiance>, Error> {
    Ok(match method {
        Method::Exact { level } => Box::new(ExactIrradiance::new(probe, *level)?),
        Method::Sh { order, window } => Box::new(sh_from_probe(probe, *order, *window)?),
        Method::Mc(p) => Box::new(McIrradiance::new(probe, p)?),
        Method::Hybrid(p) => Box::new(HybridIrradiance::new(probe, p)?),
        Method::Table { level, face } => {
            Box::new(TableIrradiance::new(&ExactIrradiance::new(probe, *level)?, *face)?)
        }
    })
}

/// Projects `probe` to SH of `order` and convolves it: the `sh` method.
pub fn sh_from_probe(probe: &Probe, order: usize, window: Window) -> Result<ShIrradiance, Error> {
    if order > sh::MAX_ORDER {
        return Err(Error::parameter("order", format!("SH order {order} is more than {}", sh::MAX_ORDER)));
    }
    let coefficients = sh::project_probe(probe, order)?;
    Ok(ShIrradiance::new(&coefficients, order, window))
}

/// Bakes E/π into an image of `mapping` at `width × height`; invalid pixels stay black.
pub fn bake(
    irradiance: &dyn Irradiance,
    mapping: Mapping,
    width: usize,
    height: usize,
) -> Result<HdrImage, Error> {
    let g = relume_probe::Geometry::new(mapping, width, height)?;
    let normals: Vec<Option<Direction>> =
        (0..g.len()).map(|i| g.pixel_direction(i % width, i / width)).collect();
    let valid: Vec<Direction> = normals.iter().flatten().copied().collect();
    let values = irradiance.eval_batch(&valid);
    let mut it = values.into_iter();
    let pixels =
        normals.iter().map(|n| if n.is_some() { it.next().unwrap_or([0.0; 3]) } else { [0.0; 3] }).collect();
    HdrImage::new(width, height, pixels)
}
