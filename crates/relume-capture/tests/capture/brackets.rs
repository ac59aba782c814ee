//! Brackets made from a real probe, merged back: the scene must return up to one global scale,
//! and the recovered response must be the camera's.

use crate::synthetic::{self, Format};

use std::path::PathBuf;

use relume_capture::{Bracket, Exposure, MergeOptions, Merged, Response, merge, read_exif, read_photo};
use relume_probe::HdrImage;
use relume_probe::io::{ReadOptions, read_image};

/// A Poly Haven probe (an overcast bridge, about 11 stops from its darkest to its brightest
/// pixels), halved to 512×256 to keep the test quick.
fn scene() -> Option<HdrImage> {
    let path = relume_testkit::shared("probes/polyhaven_1k/adams_place_bridge_1k.hdr")?;
    let image = read_image(&path, &ReadOptions::default()).unwrap().image;
    let (pixels, w, h) = relume_testkit::box_downsample(image.pixels(), image.width(), image.height(), 2);
    Some(HdrImage::new(w, h, pixels).unwrap())
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relume-capture-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The folder the brackets with `noise` go in (one per set, as the tests run side by side):
/// `RELUME_BRACKETS_OUT` keeps the JPEG set (for the OpenCV peer run).
fn bracket_dir(format: Format, noise: f64) -> PathBuf {
    match std::env::var_os("RELUME_BRACKETS_OUT") {
        Some(d) if format == Format::Jpeg => {
            std::fs::create_dir_all(&d).unwrap();
            PathBuf::from(d)
        }
        _ => temp_dir(&format!("{}-{noise}", if format == Format::Jpeg { "jpeg" } else { "png" })),
    }
}

fn merge_files(
    files: &[PathBuf],
    exposures: &[Exposure],
    options: &MergeOptions,
) -> relume_probe::Result<Merged> {
    let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    let load = |i: usize| read_photo(&files[i], 1 << 26);
    merge(&Bracket { names: &names, exposures, load: &load }, options)
}

/// Mean relative error per channel over the well-exposed pixels, after the one scale that
/// best maps the merge onto the scene (their median ratio).
fn scene_error(set: &synthetic::Set, merged: &Merged) -> (f64, usize) {
    let offset = set.offsets[merged.reference];
    let (w, h) = set.size;
    let mut pairs = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let truth = synthetic::scene_at(set, offset, x, y);
            if synthetic::well_exposed(set, truth) {
                pairs.push((truth, merged.image.get(x, y)));
            }
        }
    }
    let mut ratios: Vec<f64> =
        pairs.iter().map(|(t, m)| f64::from(t[1]) / f64::from(m[1]).max(1e-30)).collect();
    ratios.sort_by(f64::total_cmp);
    let scale = ratios[ratios.len() / 2];
    let total: f64 = pairs
        .iter()
        .map(|(t, m)| {
            (0..3)
                .map(|c| (scale * f64::from(m[c]) - f64::from(t[c])).abs() / f64::from(t[c]).max(1e-30))
                .sum::<f64>()
                / 3.0
        })
        .sum();
    (total / pairs.len() as f64, pairs.len())
}

/// The largest relative difference between the recovered curve and the camera's over codes
/// 10–245, after the best scale (the curve's own scale is a convention).
fn response_error(response: &Response) -> f64 {
    let mut worst = 0.0f64;
    for curve in &response.curves {
        let logs: Vec<f64> =
            (10..=245).map(|z| (f64::from(curve[z]) / synthetic::inverse(z as f64)).ln()).collect();
        let scale = (logs.iter().sum::<f64>() / logs.len() as f64).exp();
        for z in 10..=245 {
            let ratio = f64::from(curve[z]) / (scale * synthetic::inverse(z as f64));
            worst = worst.max((ratio - 1.0).abs());
        }
    }
    worst
}

/// Merges a synthetic set with `noise` codes of noise and checks it against its scene; returns
/// the merge's mean error and the response's largest error.
fn merged_set(
    format: Format,
    noise: f64,
    exposures: impl Fn(&synthetic::Set) -> Vec<Exposure>,
) -> Option<(f64, f64)> {
    let scene = scene()?;
    let dir = bracket_dir(format, noise);
    // Six photos over 10 stops, up to 3 pixels of shake.
    let set = synthetic::write(&dir, &scene, &synthetic::times(6, 10.0), (4, noise), format);
    let merged = merge_files(&set.files, &exposures(&set), &MergeOptions::default()).unwrap();
    // The shake the writer applied, seen from the reference photo.
    let reference = set.offsets[merged.reference];
    for (shift, offset) in merged.shifts.iter().zip(&set.offsets) {
        let expected = (reference.0 as i32 - offset.0 as i32, reference.1 as i32 - offset.1 as i32);
        assert_eq!(*shift, expected, "alignment");
    }
    let (error, pixels) = scene_error(&set, &merged);
    let curve = response_error(&merged.response);
    eprintln!(
        "merged: {:.3}% mean error over {pixels} pixels; response within {:.3}%",
        100.0 * error,
        100.0 * curve
    );
    match std::env::var_os("RELUME_BRACKETS_OUT") {
        Some(_) => keep_for_peers(&dir, &set, &merged),
        None => {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    Some((error, curve))
}

#[test]
fn jpeg_brackets_of_a_real_probe_merge_back_to_it() {
    let exif = |set: &synthetic::Set| -> Vec<Exposure> {
        let read: Vec<Exposure> =
            set.files.iter().map(|f| read_exif(f).unwrap().expect("EXIF time")).collect();
        for (e, t) in read.iter().zip(&set.times) {
            assert_eq!((e.seconds, e.f_number, e.iso), (synthetic::stored_time(*t), Some(8.0), Some(100.0)));
        }
        read
    };
    let Some((error, curve)) = merged_set(Format::Jpeg, 0.6, exif) else { return };
    // The bounds: 3% mean over the well-exposed pixels (measured 1.4%), and the
    // response within 2% over codes 10–245 (measured 1.3%; 0.75–1.36% over seven offsets of the
    // reader's dither). Rounding blue from Y + 1.772 (Cb − 128) instead, as libjpeg does, puts
    // it 6.7% low at code 10.
    assert!(error < 0.03, "mean error {error}");
    assert!(curve < 0.02, "response error {curve}");
}

/// The times the writer used, with the aperture and ISO its JPEGs state.
fn given(set: &synthetic::Set) -> Vec<Exposure> {
    set.times.iter().map(|&t| Exposure { seconds: t, f_number: Some(8.0), iso: Some(100.0) }).collect()
}

#[test]
fn lossless_brackets_recover_the_response_within_two_percent() {
    let Some((error, curve)) = merged_set(Format::Png, 0.6, given) else { return };
    // The bounds: 3% mean, and the response within 2% over codes 10–245.
    assert!(error < 0.03, "mean error {error}");
    assert!(curve < 0.02, "response error {curve}");
}

/// Twice the noise. Debevec–Malik's smoothness on g″ lets noise grow a wave in g that the
/// photos cannot see (6.8% here, 17% at 1.5 codes); smoothness against ln z holds it down.
#[test]
fn noisier_brackets_still_recover_the_response_within_two_percent() {
    let noise = 1.2;
    let Some((error, curve)) = merged_set(Format::Png, noise, given) else { return };
    assert!(error < 0.03, "mean error {error}");
    assert!(curve < 0.02, "response error {curve}");
}

/// What the OpenCV peer script needs beside the JPEGs: the scene in the reference photo's
/// frame, relume's merge, the gain and the times.
fn keep_for_peers(dir: &std::path::Path, set: &synthetic::Set, merged: &Merged) {
    let (w, h) = set.size;
    let offset = set.offsets[merged.reference];
    let truth: Vec<[f32; 3]> = (0..w * h).map(|i| synthetic::scene_at(set, offset, i % w, i / w)).collect();
    std::fs::write(dir.join("truth.pfm"), relume_testkit::files::pfm(w, h, &truth)).unwrap();
    std::fs::write(dir.join("relume.pfm"), relume_testkit::files::pfm(w, h, merged.image.pixels())).unwrap();
    let times: Vec<String> = set.times.iter().map(|t| synthetic::stored_time(*t).to_string()).collect();
    let text = format!(
        "{{\"gain\": {}, \"times\": [{}], \"reference\": {}}}",
        set.gain,
        times.join(", "),
        merged.reference
    );
    std::fs::write(dir.join("bracket.json"), text).unwrap();
}
