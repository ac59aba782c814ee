//! Colour JPEGs as relume reads them, against another decoder's codes and a closed form.

use std::path::PathBuf;

use jpeg_encoder::{ColorType, Encoder, SamplingFactor};
use relume_capture::read_photo;

fn temp_file(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relume-capture-jpeg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Smooth colour ramps that cross every code of each channel, with a little texture.
fn colours(w: usize, h: usize) -> Vec<u8> {
    (0..w * h)
        .flat_map(|i| {
            let (x, y) = ((i % w) as f64 / w as f64, (i / w) as f64 / h as f64);
            let t = ((i * 7919) % 13) as f64;
            [255.0 * x, 255.0 * y, 255.0 * (1.0 - 0.5 * x - 0.4 * y) + t].map(|v| v.clamp(0.0, 255.0) as u8)
        })
        .collect()
}

/// The mean of each channel of `codes`, RGB after RGB.
fn means(codes: impl Iterator<Item = f64> + Clone) -> [f64; 3] {
    let n = codes.clone().count() as f64 / 3.0;
    std::array::from_fn(|c| codes.clone().skip(c).step_by(3).sum::<f64>() / n)
}

/// Each code is the `image` crate's (zune-jpeg converting and rounding), give or take the
/// dither's one code, and the two agree on average: the reader's own conversion is JFIF's, at
/// full chroma resolution and at half.
#[test]
fn colour_jpegs_read_within_a_code_of_the_image_crate() {
    let (w, h) = (160, 96);
    for (quality, sampling) in [(100, SamplingFactor::F_1_1), (90, SamplingFactor::F_2_2)] {
        let path = temp_file(&format!("ramps_{quality}.jpg"));
        let mut encoder = Encoder::new_file(&path, quality).unwrap();
        encoder.set_sampling_factor(sampling);
        encoder.encode(&colours(w, h), w as u16, h as u16, ColorType::Rgb).unwrap();
        let ours = read_photo(&path, 1 << 20).unwrap();
        let theirs = image::open(&path).unwrap().into_rgb8().into_raw();
        std::fs::remove_file(&path).unwrap();
        let worst = ours.codes().iter().zip(&theirs).map(|(a, b)| a.abs_diff(u16::from(*b))).max();
        assert!(worst <= Some(1), "quality {quality}: {worst:?}");
        let (a, b) =
            (means(ours.codes().iter().map(|&c| f64::from(c))), means(theirs.iter().map(|&c| f64::from(c))));
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() < 0.1, "quality {quality}, channel {c}: {a:?} against {b:?}");
        }
    }
}

/// A flat colour stored as Y = 60, Cb = 129, Cr = 126 (exactly: a flat block's DCT is its DC
/// term alone) is R = 60 − 2·1.402, G = 60 − 0.344136 + 2·0.714136, B = 60 + 1.772. Rounded,
/// as the `image` crate does, blue reads 62 at every pixel, 0.228 of a code high; dithered, the
/// mean is the closed form's.
#[test]
fn a_flat_colour_reads_as_jfif_says_on_average() {
    let n = 64;
    let path = temp_file("flat.jpg");
    let stored: Vec<u8> = (0..n * n).flat_map(|_| [60u8, 129, 126]).collect();
    Encoder::new_file(&path, 100).unwrap().encode(&stored, n as u16, n as u16, ColorType::Ycbcr).unwrap();
    let ours = read_photo(&path, 1 << 20).unwrap();
    let theirs = image::open(&path).unwrap().into_rgb8().into_raw();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(means(theirs.iter().map(|&c| f64::from(c))), [57.0, 61.0, 62.0]);
    let exact = [60.0 - 2.0 * 1.402, 60.0 - 0.344_136 + 2.0 * 0.714_136, 60.0 + 1.772];
    let got = means(ours.codes().iter().map(|&c| f64::from(c)));
    for c in 0..3 {
        assert!((got[c] - exact[c]).abs() < 0.01, "channel {c}: {got:?} against {exact:?}");
    }
}

/// A JPEG cut short is refused, naming the file, where the decoders would fill the rest of
/// the photo with grey; bytes after the end (a camera's trailer) are kept.
#[test]
fn a_jpeg_cut_short_is_refused_and_a_trailer_is_not() {
    let (w, h) = (64, 48);
    let path = temp_file("whole.jpg");
    Encoder::new_file(&path, 95).unwrap().encode(&colours(w, h), w as u16, h as u16, ColorType::Rgb).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = temp_file("cut.jpg");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let error = read_photo(&cut, 1 << 20).unwrap_err();
    assert_eq!(error.kind(), relume_probe::ErrorKind::Truncated);
    assert!(error.to_string().contains("cut.jpg"), "{error}");
    let trailer = temp_file("trailer.jpg");
    std::fs::write(&trailer, [&bytes[..], b"a camera's own data"].concat()).unwrap();
    assert_eq!(read_photo(&trailer, 1 << 20).unwrap(), read_photo(&path, 1 << 20).unwrap());
    for p in [path, cut, trailer] {
        std::fs::remove_file(p).unwrap();
    }
}
