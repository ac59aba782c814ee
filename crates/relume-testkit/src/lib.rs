//! The test kit of the relume workspace: what its tests, benches and `cargo xtask regress`
//! share, written once.
//!
//! - [`shared`] finds `../shared/data`, skipping with a notice (or failing under
//!   `RELUME_REQUIRE_DATA=1`) when it is absent;
//! - [`RelErrors`] holds the relative errors of an image against a reference, and [`Check`]s
//!   bound them: a list of checks, each with where its bound came from, where an empty list fails;
//! - [`brute_force`] is an irradiance that shares no code with relume: a plain sum over a
//!   lat-long image's pixels, for goldens and for tests of the prefilter itself;
//! - [`files`] writes PFM and OBJ bytes by hand, and [`box_downsample`] averages images down;
//! - `fifo` (Unix) makes a named pipe with a reader, for outputs written into a stream.
//!
//! **Key design decision:** plain data only — pixels as `&[[f32; 3]]` with a width, directions
//! as `[f32; 3]` — and no dependency on any relume crate, so that every crate's tests can use it
//! and nothing in it can share a bug with the code under test.
//!
//! ```
//! use relume_testkit::{Check, RelErrors};
//!
//! let reference = [[1.0f32; 3]; 4];
//! let actual = [[1.01f32; 3]; 4];
//! let errors = RelErrors::of(&actual, &reference, None);
//! // 1% everywhere: bound by the mean and the max, each bound saying where it came from.
//! errors.check("example", &[Check::mean(0.011, "the 1% put in"), Check::max(0.011, "no outlier")]);
//! ```

pub mod brute_force;
mod checks;
#[cfg(unix)]
pub mod fifo;
pub mod files;

use std::path::PathBuf;

pub use crate::checks::{Check, Metric, RelErrors};

/// The path of `rel` under the shared data folder (`RELUME_DATA`, or `../shared/data` beside
/// the workspace), or `None` after a printed notice when it is absent. With
/// `RELUME_REQUIRE_DATA=1`, as in CI, absence panics instead.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let root = shared_root();
    let path = root.join(rel);
    if path.exists() {
        return Some(path);
    }
    let required = std::env::var("RELUME_REQUIRE_DATA").is_ok_and(|v| v == "1");
    assert!(!required, "RELUME_REQUIRE_DATA=1 but {} is missing", path.display());
    eprintln!(
        "notice: skipping, {} is not here (set RELUME_REQUIRE_DATA=1 to make this an error)",
        path.display()
    );
    None
}

/// The shared data folder, whether or not it exists.
pub fn shared_root() -> PathBuf {
    std::env::var_os("RELUME_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"))
}

/// A `width × height` image box-filtered down by `factor` (edge blocks clamp to the image);
/// returns the pixels and the new size.
pub fn box_downsample(
    pixels: &[[f32; 3]],
    width: usize,
    height: usize,
    factor: usize,
) -> (Vec<[f32; 3]>, usize, usize) {
    if factor <= 1 {
        return (pixels.to_vec(), width, height);
    }
    let (w, h) = ((width / factor).max(1), (height / factor).max(1));
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let mut sum = [0.0f32; 3];
            for dy in 0..factor {
                for dx in 0..factor {
                    let (sx, sy) = ((x * factor + dx).min(width - 1), (y * factor + dy).min(height - 1));
                    let p = pixels[sy * width + sx];
                    for c in 0..3 {
                        sum[c] += p[c];
                    }
                }
            }
            out.push(sum.map(|s| s / (factor * factor) as f32));
        }
    }
    (out, w, h)
}
