//! Capture for relume: from the photographer's files to HDR light. Bracketed photos become
//! one HDR image ([`merge`]) through a camera response that is known or recovered from the
//! bracket itself (Debevec and Malik 1997), after aligning hand-held shots (Ward 2003); a
//! mirror ball is found in a photo ([`find_ball`]); two views of one ball become one probe
//! ([`merge_balls`]).
//!
//! **Key design decision:** a bracket is a list of exposures and a function that decodes photo
//! `i` on demand, so that merging holds two photos and the running sums, never the whole set:
//! seven 24-megapixel photos merge in a few images' worth of memory. Photos stay integer codes
//! ([`Photo`]) until the response turns them into light.
//!
//! ```
//! use relume_capture::{Bracket, Exposure, MergeOptions, Photo, Response, ResponseChoice, merge};
//!
//! // Two sRGB exposures one stop apart of a flat grey scene.
//! let photo = |code: u16| Photo::new(4, 4, 8, vec![code; 48]);
//! let (dark, bright) = (photo(100)?, photo(136)?);
//! let names = ["dark.png".to_string(), "bright.png".to_string()];
//! let exposures = [Exposure::seconds(0.5), Exposure::seconds(1.0)];
//! let load = |i: usize| Ok(if i == 0 { dark.clone() } else { bright.clone() });
//! let bracket = Bracket { names: &names, exposures: &exposures, load: &load };
//! let options = MergeOptions { response: ResponseChoice::Known(Response::srgb(8)), align_levels: 0 };
//! let merged = merge(&bracket, &options)?;
//! // sRGB 136 is about twice the light of 100: both photos agree on the scene.
//! let value = merged.image.get(0, 0)[1];
//! assert!((value - 0.2462).abs() < 0.01, "{value}");
//! # Ok::<(), relume_probe::Error>(())
//! ```

pub mod align;
mod ball;
mod balls;
mod exposure;
mod merge;
mod photo;
pub mod response;

pub use crate::ball::{Circle, Found, find_ball};
pub use crate::balls::{BallsOptions, Disagreement, MergedBalls, merge_balls};
pub use crate::exposure::{Exposure, all_have_settings, read_exif};
pub use crate::merge::{
    Bracket, Clipping, DEFAULT_SAMPLES, MIN_SAMPLES, MergeOptions, Merged, ResponseChoice, merge,
};
pub use crate::photo::Photo;
#[cfg(feature = "decode")]
pub use crate::photo::read as read_photo;
pub use crate::response::Response;
