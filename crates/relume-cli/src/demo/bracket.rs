//! The demo's photographer: the mirror ball shot at five exposures through a camera response
//! that is not sRGB, stored as 8-bit codes, then merged back with the response recovered from
//! the shots themselves, as `relume hdr merge` does with a real bracket.

use anyhow::Result;
use relume_capture::{Bracket, Exposure, MergeOptions, Photo, merge};
use relume_probe::{Mapping, Probe, Rotation, luminance};
use serde::Serialize;

/// Five exposures, four stops apart (three would clip the sun in the shortest).
const PHOTOS: usize = 5;
const STOPS_APART: f64 = 4.0;

/// What the merge got back.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct BallCapture {
    pub photos: usize,
    pub stops_apart: f64,
    /// Mean relative error of the merged ball against the rendered one, over the pixels some
    /// photo exposed well, after one scale.
    pub merge_error: f64,
    /// Pixels clipped in every photo.
    pub clipped_pixels: usize,
}

/// The camera: a gamma of 2.2 with a soft shoulder, white at 1.
fn camera(e: f64) -> f64 {
    let u = e.max(0.0).powf(1.0 / 2.2);
    (1.15 * u / (1.0 + 0.15 * u)).min(1.0)
}

/// The ball photographed and merged, in the rendered ball's units (one scale, as a grey card
/// in the scene would give it).
pub fn photographed(ball: &Probe) -> Result<(Probe, BallCapture)> {
    let image = ball.image();
    let mut lum: Vec<f32> = image.pixels().iter().map(|p| luminance(*p)).filter(|l| *l > 0.0).collect();
    lum.sort_by(f32::total_cmp);
    let median = f64::from(lum[lum.len() / 2]);
    // The longest exposure puts the median two stops over mid-grey.
    let gain = 0.8 / median;
    let times: Vec<f64> =
        (0..PHOTOS).map(|j| (STOPS_APART * (j as f64 + 1.0 - PHOTOS as f64)).exp2()).collect();
    let shoot = |t: f64| -> relume_probe::Result<Photo> {
        let codes = image
            .pixels()
            .iter()
            .flat_map(|p| p.map(|v| (255.0 * camera(f64::from(v) * gain * t)).round() as u16))
            .collect();
        Photo::new(image.width(), image.height(), 8, codes)
    };
    let names: Vec<String> = (0..PHOTOS).map(|j| format!("ball_{j}.jpg")).collect();
    let exposures: Vec<Exposure> = times.iter().map(|&t| Exposure::seconds(t)).collect();
    let load = |i: usize| shoot(times[i]);
    let merged = merge(
        &Bracket { names: &names, exposures: &exposures, load: &load },
        &MergeOptions { align_levels: 0, ..MergeOptions::default() },
    )?;
    let well =
        |v: f32| times.iter().any(|t| (10.0..=245.0).contains(&(255.0 * camera(f64::from(v) * gain * t))));
    let pairs: Vec<([f32; 3], [f32; 3])> = image
        .pixels()
        .iter()
        .zip(merged.image.pixels())
        .filter(|(t, _)| t.iter().all(|v| well(*v)))
        .map(|(t, m)| (*t, *m))
        .collect();
    let mut ratios: Vec<f64> =
        pairs.iter().map(|(t, m)| f64::from(t[1]) / f64::from(m[1]).max(1e-30)).collect();
    ratios.sort_by(f64::total_cmp);
    let scale = ratios[ratios.len() / 2];
    let error = pairs
        .iter()
        .map(|(t, m)| {
            (0..3)
                .map(|c| (scale * f64::from(m[c]) - f64::from(t[c])).abs() / f64::from(t[c]).max(1e-30))
                .sum::<f64>()
                / 3.0
        })
        .sum::<f64>()
        / pairs.len().max(1) as f64;
    let mut out = merged.image;
    out.scale([scale as f32; 3]);
    let capture = BallCapture {
        photos: PHOTOS,
        stops_apart: STOPS_APART,
        merge_error: error,
        clipped_pixels: merged.clipping.clipped,
    };
    Ok((Probe::new(out, Mapping::MirrorBall, Rotation::IDENTITY)?, capture))
}
