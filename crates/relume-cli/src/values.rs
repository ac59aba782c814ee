//! Typed flag values, parsed and validated once by clap before any command runs (as ripgrep
//! does): a bad value fails with its flag's name and the rule it broke.

use std::path::PathBuf;

use glam::Vec3;

/// The largest image side any `--size` accepts.
pub const MAX_SIDE: usize = 1 << 16;

/// `--size`: `N` or `WxH`, sides from 1 to [`MAX_SIDE`]. What `N` means is the command's: a
/// probe mapping's natural size (a lat-long width, a ball's side, a cube face), or a square.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Size {
    /// One number.
    Side(usize),
    /// Width and height.
    Exact(usize, usize),
}

impl Size {
    /// Width and height, with `N` as an `N × N` square.
    pub fn square_or_exact(self) -> (usize, usize) {
        match self {
            Size::Side(n) => (n, n),
            Size::Exact(w, h) => (w, h),
        }
    }

    /// Width and height for a probe mapping, with `N` as its natural size.
    pub fn for_mapping(self, mapping: relume_probe::Mapping) -> Result<(usize, usize), String> {
        let (w, h) = match self {
            Size::Side(n) => mapping.size_for(n),
            Size::Exact(w, h) => (w, h),
        };
        mapping.check_size(w, h)?;
        Ok((w, h))
    }
}

impl std::fmt::Display for Size {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Size::Side(n) => write!(f, "{n}"),
            Size::Exact(w, h) => write!(f, "{w}x{h}"),
        }
    }
}

/// Parses `--size`.
pub fn size(text: &str) -> Result<Size, String> {
    let side = |t: &str| t.trim().parse::<usize>().ok().filter(|&v| (1..=MAX_SIDE).contains(&v));
    let bad = || format!("expected N or WxH with sides from 1 to {MAX_SIDE}");
    match text.split_once(['x', 'X']) {
        Some((w, h)) => match (side(w), side(h)) {
            (Some(w), Some(h)) => Ok(Size::Exact(w, h)),
            _ => Err(bad()),
        },
        None => side(text).map(Size::Side).ok_or_else(bad),
    }
}

/// Parses `X,Y,Z` as three finite numbers.
pub fn triple(text: &str) -> Result<Vec3, String> {
    let parts: Vec<f32> = text
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| "expected three numbers X,Y,Z".to_string())?;
    match parts.as_slice() {
        [x, y, z] if parts.iter().all(|v| v.is_finite()) => Ok(Vec3::new(*x, *y, *z)),
        _ => Err("expected three finite numbers X,Y,Z".into()),
    }
}

/// `--ball-crop`: a rectangle in pixels (fractions allowed, as `probe find-ball` prints them),
/// or `auto` to find the ball.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Crop {
    /// Find the ball's circle in the photo.
    Auto,
    /// Left, top, width, height.
    Rect([f64; 4]),
}

/// Parses `--ball-crop X,Y,W,H|auto`.
pub fn crop(text: &str) -> Result<Crop, String> {
    if text.trim() == "auto" {
        return Ok(Crop::Auto);
    }
    let parts: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| "expected X,Y,W,H in pixels, or auto".to_string())?;
    match parts.as_slice() {
        [x, y, w, h] if parts.iter().all(|v| v.is_finite()) && *w > 0.0 && *h > 0.0 && w == h => {
            Ok(Crop::Rect([*x, *y, *w, *h]))
        }
        [_, _, w, h] if w != h => Err(format!("a ball's square has W = H, not {w} and {h}")),
        [_, _, _, _] => Err("the crop's width and height must be positive".into()),
        _ => Err("expected four numbers X,Y,W,H, or auto".into()),
    }
}

/// `--response`.
#[derive(Clone, Debug, PartialEq)]
pub enum ResponseArg {
    /// The sRGB curve.
    Srgb,
    /// Codes proportional to light.
    Linear,
    /// Debevec–Malik from the photos.
    Recover,
    /// A curve saved by `--save-response`.
    File(std::path::PathBuf),
}

/// Parses `--response srgb|linear|recover|FILE`.
pub fn response(text: &str) -> Result<ResponseArg, String> {
    Ok(match text.trim() {
        "srgb" => ResponseArg::Srgb,
        "linear" => ResponseArg::Linear,
        "recover" => ResponseArg::Recover,
        "" => return Err("expected srgb, linear, recover or a response file".into()),
        file => ResponseArg::File(file.into()),
    })
}

/// Exposure times in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct Times(pub Vec<f64>);

/// Parses `--exposures T1,T2,...`: positive seconds, or fractions such as 1/250.
pub fn times(text: &str) -> Result<Times, String> {
    let one = |p: &str| -> Result<f64, String> {
        let v = match p.split_once('/') {
            Some((n, d)) => number(n.trim())? / number(d.trim())?,
            None => number(p.trim())?,
        };
        if v.is_finite() && v > 0.0 { Ok(v) } else { Err(format!("{p}: an exposure time must be positive")) }
    };
    Ok(Times(text.split(',').map(one).collect::<Result<_, _>>()?))
}

/// What camera pixels that miss the mesh show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// The probe.
    Probe,
    /// A linear colour (black is `[0; 3]`).
    Color([f32; 3]),
}

/// Parses `--background probe|black|R,G,B`.
pub fn background(text: &str) -> Result<Background, String> {
    match text.trim() {
        "probe" => Ok(Background::Probe),
        "black" => Ok(Background::Color([0.0; 3])),
        other => {
            // One value is a grey, as a world colour is often given.
            let c = match number_f32(other) {
                Ok(grey) => [grey; 3],
                Err(_) => triple(other)
                    .map_err(|_| "expected probe, black, a grey value, or R,G,B in linear radiance")?
                    .to_array(),
            };
            if c.iter().any(|v| *v < 0.0) {
                return Err("colours may not be negative".into());
            }
            Ok(Background::Color(c))
        }
    }
}

fn number(text: &str) -> Result<f64, String> {
    let v: f64 = text.trim().parse().map_err(|_| format!("{text:?} is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{text} is not finite"));
    }
    Ok(v)
}

/// A number that single precision holds: finite there too, and not rounded to 0.
fn number_f32(text: &str) -> Result<f32, String> {
    let v = number(text)?;
    let single = v as f32;
    if !single.is_finite() || (single == 0.0 && v != 0.0) {
        return Err(format!("{text} is outside single precision's range"));
    }
    Ok(single)
}

/// A whole number from `lo` to `hi`, where `what` says what it counts.
fn whole<T>(text: &str, (lo, hi): (T, T), what: &str) -> Result<T, String>
where
    T: std::str::FromStr + PartialOrd + std::fmt::Display,
{
    match text.trim().parse::<T>() {
        Ok(v) if v >= lo && v <= hi => Ok(v),
        _ => Err(format!("expected {what} from {lo} to {hi}, got {text}")),
    }
}

/// An SH order that the prefilter evaluates.
pub fn sh_order(text: &str) -> Result<usize, String> {
    whole(text, (0, relume_prefilter::sh::MAX_ORDER), "an SH order")
}

/// Monte Carlo samples per normal.
pub fn mc_samples(text: &str) -> Result<usize, String> {
    whole(text, (1, relume_prefilter::MAX_MC_SAMPLES), "a sample count")
}

/// A level of the probe's pyramid: blocks of 2^K pixels a side.
pub fn level(text: &str) -> Result<u32, String> {
    whole(text, (0, relume_prefilter::samples::MAX_LEVEL), "a level")
}

/// A table's cube face, in texels a side.
pub fn table_face(text: &str) -> Result<usize, String> {
    let faces = relume_prefilter::TABLE_FACES;
    whole(text, (*faces.start(), *faces.end()), "texels a side")
}

/// Sub-pixel samples of a camera's film.
pub fn spp(text: &str) -> Result<usize, String> {
    whole(text, (1, relume_render::MAX_SPP), "samples per pixel")
}

/// A limit on a count that only a count of at least 1 makes (triangles).
pub fn limit(text: &str) -> Result<usize, String> {
    at_least(text, 1, "a whole number")
}

/// A UDIM tile: 1001 + column + 10 · row, ten columns and a hundred rows.
pub fn udim(text: &str) -> Result<u32, String> {
    let (first, last) = (relume_raster::mesh::FIRST_TILE, relume_raster::mesh::LAST_TILE);
    match text.trim().parse::<u32>() {
        Ok(tile) if (first..=last).contains(&tile) => Ok(tile),
        _ => Err(format!("a UDIM tile is a number from {first} to {last}, got {text}")),
    }
}

/// A texture page, `PAGE=FILE`: a number from 1001 to 1999 is a UDIM tile, anything else a
/// material's name.
pub fn page(text: &str) -> Result<crate::args::Page, String> {
    use crate::args::{Page, PageFaces};
    let Some((key, file)) = text.split_once('=').filter(|(k, f)| !k.is_empty() && !f.is_empty()) else {
        return Err(format!("a page is PAGE=FILE, a material or UDIM tile and its texture, got {text}"));
    };
    let faces = match udim(key) {
        Ok(tile) => PageFaces::Tile(tile),
        Err(_) => PageFaces::Material(key.to_string()),
    };
    Ok(Page { faces, file: PathBuf::from(file) })
}

/// Patches sampled for a camera response's recovery.
pub fn patches(text: &str) -> Result<usize, String> {
    at_least(text, relume_capture::MIN_SAMPLES, "patches")
}

/// A whole number of at least `min`, where `what` says what it counts.
fn at_least(text: &str, min: usize, what: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(v) if v >= min => Ok(v),
        _ => Err(format!("expected {what}: {min} or more, got {text}")),
    }
}

/// A finite number, negative allowed (exposures in stops, angles).
pub fn finite(text: &str) -> Result<f32, String> {
    number_f32(text)
}

/// A finite number above 0 (angles, thresholds).
pub fn positive(text: &str) -> Result<f32, String> {
    let v = number_f32(text)?;
    if v <= 0.0 {
        return Err(format!("must be positive, got {text}"));
    }
    Ok(v)
}

/// A gain on radiance: above 0, and within 2^±100 as `--exposure` in stops is, so that a
/// pixel's value stays in single precision's range.
pub fn scale(text: &str) -> Result<f32, String> {
    let v = positive(text)?;
    if !(2f32.powi(-100)..=2f32.powi(100)).contains(&v) {
        return Err(format!("{text} is a gain of 2^{:.0}; expected 2^-100 to 2^100", v.log2()));
    }
    Ok(v)
}

/// A finite number above 0, in double precision (the response's smoothness weight).
pub fn positive_f64(text: &str) -> Result<f64, String> {
    let v = number(text)?;
    if v <= 0.0 {
        return Err(format!("must be positive, got {text}"));
    }
    Ok(v)
}

/// A relative error in (0, 1), as a fraction or a percentage: `0.02` or `2%`. Whoever types
/// `--tolerance 2` means 2%, not the 200% it would be taken for, so 1 and more are refused.
pub fn tolerance(text: &str) -> Result<f64, String> {
    let v = share(text)?;
    if v <= 0.0 {
        return Err(format!("must be positive, got {text}"));
    }
    if v >= 1.0 {
        return Err(format!(
            "{text} is an error of {:.0}%; give a fraction or a percentage: 0.02 or 2% for 2%",
            v * 100.0
        ));
    }
    Ok(v)
}

/// A share written as a fraction or as a percentage: `0.02` or `2%`.
fn share(text: &str) -> Result<f64, String> {
    match text.trim().strip_suffix('%') {
        Some(percent) => Ok(number(percent)? / 100.0),
        None => number(text),
    }
}

/// A fraction in [0, 1), or a percentage below 100% (the irradiance floor, visibility's
/// tolerance), as `--tolerance` takes it.
pub fn fraction(text: &str) -> Result<f32, String> {
    let v = share(text)?;
    if !(0.0..1.0).contains(&v) {
        return Err(format!("must be a fraction in [0, 1) or a percentage below 100%, got {text}"));
    }
    Ok(v as f32)
}

/// An albedo in (0, 1] (a reference material).
pub fn albedo(text: &str) -> Result<f32, String> {
    let v = number(text)?;
    if !(v > 0.0 && v <= 1.0) {
        return Err(format!("an albedo must be in (0, 1], got {text}"));
    }
    Ok(v as f32)
}

/// A field of view in (0°, 180°).
pub fn fov(text: &str) -> Result<f32, String> {
    let v = number(text)?;
    if !(v > 0.0 && v < 180.0) {
        return Err(format!("a field of view must be in (0, 180) degrees, got {text}"));
    }
    Ok(v as f32)
}

/// An exposure in stops that keeps radiance finite: within ±100.
pub fn stops(text: &str) -> Result<f32, String> {
    let v = number(text)?;
    if v.abs() > 100.0 {
        return Err(format!("{text} stops is a gain of 2^{text}; expected -100 to 100"));
    }
    Ok(v as f32)
}

/// A preview's exposure: chosen from the image, or in stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exposure {
    /// The image's log-average luminance at middle grey.
    Auto,
    /// This many stops.
    Stops(f32),
}

/// Parses `--exposure auto|EV`.
pub fn exposure(text: &str) -> Result<Exposure, String> {
    match text.trim() {
        "auto" => Ok(Exposure::Auto),
        other => stops(other).map(Exposure::Stops).map_err(|e| format!("expected auto or stops: {e}")),
    }
}

/// `--clip-level N|off`: the 8-bit code from which an LDR channel is clipped, or none.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ClipLevel(pub Option<u8>);

/// Parses `--clip-level`: a code from 1 to 255, or `off`.
pub fn clip_level(text: &str) -> Result<ClipLevel, String> {
    match text.trim() {
        "off" => Ok(ClipLevel(None)),
        t => t
            .parse::<u8>()
            .ok()
            .filter(|&v| v > 0)
            .map(|v| ClipLevel(Some(v)))
            .ok_or_else(|| "expected an 8-bit code from 1 to 255, or off".into()),
    }
}

/// `--bounces N|auto`: how many times relighting passes the mesh's light back onto itself.
pub fn bounces(text: &str) -> Result<relume_visibility::Bounces, String> {
    let max = relume_visibility::MAX_BOUNCES;
    match text.trim() {
        "auto" => Ok(relume_visibility::Bounces::Auto),
        other => match other.parse::<u32>() {
            Ok(n) if n <= max => Ok(relume_visibility::Bounces::Fixed(n)),
            _ => Err(format!("expected auto or a count from 0 to {max}")),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each parser from a table: (input, what it gives, or the start of its error).
    #[test]
    fn values_parse_or_say_why_not() {
        assert_eq!(size("512"), Ok(Size::Side(512)));
        assert_eq!(bounces("auto"), Ok(relume_visibility::Bounces::Auto));
        assert_eq!(bounces("0"), Ok(relume_visibility::Bounces::Fixed(0)));
        assert_eq!(bounces("16"), Ok(relume_visibility::Bounces::Fixed(16)));
        for bad in ["17", "-1", "many"] {
            assert!(bounces(bad).unwrap_err().starts_with("expected auto or a count"), "{bad}");
        }
        assert_eq!(size("128x64"), Ok(Size::Exact(128, 64)));
        assert_eq!(size("128X64"), Ok(Size::Exact(128, 64)));
        for bad in ["0", "0x16", "65537", "12x", "x", "-5", "big"] {
            assert!(size(bad).unwrap_err().starts_with("expected N or WxH"), "{bad}");
        }
        assert_eq!(triple("1,-2.5,3"), Ok(Vec3::new(1.0, -2.5, 3.0)));
        assert!(triple("1,2").is_err() && triple("1,2,inf").is_err() && triple("a,b,c").is_err());
        assert_eq!(crop("4,5,6,6"), Ok(Crop::Rect([4.0, 5.0, 6.0, 6.0])));
        assert_eq!(crop("4,5,6,7"), Err("a ball's square has W = H, not 6 and 7".into()));
        assert_eq!(times("1/4, 0.5,2"), Ok(Times(vec![0.25, 0.5, 2.0])));
        assert!(times("1,0").is_err() && times("a").is_err());
        assert_eq!(response("r.json"), Ok(ResponseArg::File("r.json".into())));
        assert_eq!(
            (crop("auto"), crop("0.5,1,2.5,2.5")),
            (Ok(Crop::Auto), Ok(Crop::Rect([0.5, 1.0, 2.5, 2.5])))
        );
        assert!(crop("4,5,0,0").unwrap_err().contains("positive"));
        assert_eq!(background("black"), Ok(Background::Color([0.0; 3])));
        assert_eq!(background("probe"), Ok(Background::Probe));
        assert!(background("-1,0,0").unwrap_err().contains("negative"));
        assert!(background("blue").is_err());
        assert_eq!(background("0.5"), Ok(Background::Color([0.5; 3])));
        assert!(background("-0.5").unwrap_err().contains("negative") && background("1,2").is_err());
        assert_eq!(finite("-2"), Ok(-2.0));
        assert!(finite("1e40").unwrap_err().contains("outside single precision's range"));
        assert!(positive("1e-50").unwrap_err().contains("outside single precision's range"));
        assert_eq!((scale("0.5"), scale("1e30")), (Ok(0.5), Ok(1e30)));
        assert!(scale("1e31").unwrap_err().contains("a gain of 2^103; expected 2^-100 to 2^100"));
        assert!(scale("1e-31").is_err() && scale("0").unwrap_err().contains("positive"));
        assert!(positive("-2").unwrap_err().contains("positive"));
        assert!(positive("0").is_err() && positive("nan").is_err());
        assert!(positive_f64("-0.01").unwrap_err().contains("positive"));
        assert_eq!(
            (tolerance("0.02"), tolerance("2%"), tolerance(" 0.5 % ")),
            (Ok(0.02), Ok(0.02), Ok(0.005))
        );
        assert!(tolerance("2").unwrap_err().contains("an error of 200%; give a fraction or a percentage"));
        assert!(tolerance("100%").is_err() && tolerance("1").is_err() && tolerance("0%").is_err());
        assert!(tolerance("-1%").unwrap_err().contains("positive") && tolerance("%").is_err());
        assert!(fraction("1").is_err() && fraction("0.5").is_ok() && fraction("100%").is_err());
        assert_eq!((fraction("0.5%"), fraction("0")), (Ok(0.005), Ok(0.0)));
        assert!(fraction("3").unwrap_err().contains("or a percentage below 100%"));
        assert!(albedo("0").is_err() && albedo("1").is_ok() && albedo("1.1").is_err());
        assert!(fov("0").is_err() && fov("180").is_err() && fov("35").is_ok());
        assert!(stops("200").unwrap_err().contains("-100 to 100") && stops("-3").is_ok());
        assert_eq!((clip_level("off"), clip_level("250")), (Ok(ClipLevel(None)), Ok(ClipLevel(Some(250)))));
        assert!(clip_level("0").is_err() && clip_level("256").is_err());
        assert_eq!((exposure("auto"), exposure("-1.5")), (Ok(Exposure::Auto), Ok(Exposure::Stops(-1.5))));
        assert!(exposure("bright").is_err());
    }
}
