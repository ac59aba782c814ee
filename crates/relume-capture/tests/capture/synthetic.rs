//! Brackets made from a known scene, the way a camera would make them: a non-linear response
//! that is not sRGB, 8-bit codes with noise, a few pixels of hand-held shake, and JPEGs whose
//! EXIF carries the times. The truth is the scene itself, so nothing here comes from the code
//! under test.

use std::path::{Path, PathBuf};

use relume_probe::{HdrImage, luminance};

/// The camera's response: s = 1.15u / (1 + 0.15u) with u = E^(1/2.2), a gamma with a soft
/// shoulder; E = 1 is white.
pub fn response(e: f64) -> f64 {
    let u = e.max(0.0).powf(1.0 / 2.2);
    (1.15 * u / (1.0 + 0.15 * u)).min(1.0)
}

/// Its inverse: the light of code `z` of 255.
pub fn inverse(z: f64) -> f64 {
    let s = z / 255.0;
    (s / (1.15 - 0.15 * s)).powf(2.2)
}

/// How the photos are stored.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Quality-100 JPEGs with EXIF times, f/8, ISO 100.
    Jpeg,
    /// Lossless 8-bit PNGs without EXIF.
    Png,
}

/// A set of brackets and what made it.
pub struct Set {
    /// The JPEGs, shortest exposure first.
    pub files: Vec<PathBuf>,
    /// Exposure times in seconds.
    pub times: Vec<f64>,
    /// Each photo's offset into the scene: its pixel (x, y) saw scene pixel (x + ox, y + oy).
    pub offsets: Vec<(usize, usize)>,
    /// The scene, in the units of light that reach the sensor per second.
    pub scene: HdrImage,
    /// The gain from scene light to the sensor's E per second.
    pub gain: f64,
    /// The photos' size.
    pub size: (usize, usize),
}

/// Deterministic standard normal noise (Box–Muller on a hash).
fn noise(i: u64) -> f64 {
    let h = |k: u64| {
        let mut x = k.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0xd1b5_4a32_d192_ed03;
        x ^= x >> 31;
        x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x ^= x >> 29;
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let (u1, u2) = (h(2 * i), h(2 * i + 1));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The times: `count` exposures spanning `stops`, one second the longest.
pub fn times(count: usize, stops: f64) -> Vec<f64> {
    (0..count).map(|j| (-stops + stops * j as f64 / (count - 1) as f64).exp2()).collect()
}

/// Writes the bracket of `scene` into `dir`: photos `margin` pixels smaller on each side,
/// shifted by up to 3 pixels, with `sigma` codes of noise.
pub fn write(
    dir: &Path,
    scene: &HdrImage,
    times: &[f64],
    (margin, sigma): (usize, f64),
    format: Format,
) -> Set {
    let lum: Vec<f32> = scene.pixels().iter().map(|p| luminance(*p)).collect();
    let mut sorted = lum.clone();
    sorted.sort_by(f32::total_cmp);
    let median = f64::from(sorted[sorted.len() / 2]).max(1e-6);
    // The middle exposure puts the median at code 128.
    let middle = times[times.len() / 2];
    let gain = inverse(128.0) / (median * middle);
    let (w, h) = (scene.width() - 2 * margin, scene.height() - 2 * margin);
    let shakes = [(0i64, 0i64), (2, -1), (-3, 2), (1, 3), (-2, -3), (3, 1), (-1, -2), (2, 2)];
    let mut set = Set {
        files: Vec::new(),
        times: times.to_vec(),
        offsets: Vec::new(),
        scene: scene.clone(),
        gain,
        size: (w, h),
    };
    for (j, &t) in times.iter().enumerate() {
        let (sx, sy) = shakes[j % shakes.len()];
        let (ox, oy) = ((margin as i64 + sx) as usize, (margin as i64 + sy) as usize);
        let mut codes = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let p = scene.get(x + ox, y + oy);
                for c in 0..3 {
                    let e = f64::from(p[c].max(0.0)) * gain * t;
                    let k = (((y * w + x) * 3 + c) as u64) * 16 + j as u64;
                    codes.push((255.0 * response(e) + sigma * noise(k)).clamp(0.0, 255.0));
                }
            }
        }
        let path = match format {
            Format::Jpeg => {
                let path = dir.join(format!("bracket_{j}.jpg"));
                write_jpeg(&path, &ycbcr(&codes), (w, h), t);
                path
            }
            Format::Png => {
                let path = dir.join(format!("bracket_{j}.png"));
                let codes = codes.iter().map(|z| z.round() as u8).collect();
                image::RgbImage::from_raw(w as u32, h as u32, codes).unwrap().save(&path).unwrap();
                path
            }
        };
        set.files.push(path);
        set.offsets.push((ox, oy));
    }
    set
}

/// JFIF's full-range Y, Cb, Cr of the sensor's codes, each rounded once, as a camera's JPEG
/// engine makes them from its higher-precision data. (An 8-bit RGB image saved as JPEG is
/// rounded twice: its blue response comes back 2.3% off at code 10.)
fn ycbcr(rgb: &[f64]) -> Vec<u8> {
    let code = |v: f64| v.round().clamp(0.0, 255.0) as u8;
    rgb.chunks(3)
        .flat_map(|p| {
            let (r, g, b) = (p[0], p[1], p[2]);
            [
                code(0.299 * r + 0.587 * g + 0.114 * b),
                code(128.0 - 0.168_736 * r - 0.331_264 * g + 0.5 * b),
                code(128.0 + 0.5 * r - 0.418_688 * g - 0.081_312 * b),
            ]
        })
        .collect()
}

/// A quality-100 JPEG with EXIF: the time as a fraction of seconds, f/8, ISO 100. It is
/// written by `jpeg-encoder`, which quantises as libjpeg (and so most cameras) does, to the
/// nearest step. `image`'s encoder truncates each coefficient toward zero before it rounds;
/// on these brackets that alone put the recovered red and green 3% low at code 10.
fn write_jpeg(path: &Path, ycbcr: &[u8], (w, h): (usize, usize), seconds: f64) {
    let (num, den) =
        if seconds >= 1.0 { (seconds.round() as u32, 1) } else { (1, (1.0 / seconds).round() as u32) };
    let mut app1 = b"Exif\0\0".to_vec();
    app1.extend_from_slice(&relume_testkit::files::exif(Some((num, den)), Some(80), Some(100)));
    let mut encoder = jpeg_encoder::Encoder::new_file(path, 100).unwrap();
    encoder.add_app_segment(1, app1).unwrap();
    encoder.encode(ycbcr, w as u16, h as u16, jpeg_encoder::ColorType::Ycbcr).unwrap();
}

/// The time a JPEG's EXIF says, as the writer rounded it.
pub fn stored_time(seconds: f64) -> f64 {
    if seconds >= 1.0 { seconds.round() } else { 1.0 / (1.0 / seconds).round() }
}

/// The scene's pixel under photo pixel `(x, y)` of the photo with `offset`.
pub fn scene_at(set: &Set, offset: (usize, usize), x: usize, y: usize) -> [f32; 3] {
    set.scene.get(x + offset.0, y + offset.1)
}

/// Whether every channel of the scene at `(x, y)` is well exposed (codes 10 to 245, before
/// noise) in at least one photo.
pub fn well_exposed(set: &Set, p: [f32; 3]) -> bool {
    (0..3).all(|c| {
        set.times.iter().any(|t| {
            let z = 255.0 * response(f64::from(p[c].max(0.0)) * set.gain * t);
            (10.0..=245.0).contains(&z)
        })
    })
}
