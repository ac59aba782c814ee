//! The capture commands as a black box: `hdr merge` on generated brackets and on each kind of
//! bad bracket, `probe find-ball` on a rendered ball, `--ball-crop auto`, and
//! `probe merge-balls`. Every failure names its file and writes nothing.

#[path = "support/run.rs"]
mod run;

use std::path::{Path, PathBuf};

use glam::Vec3;
use relume_probe::color::linear_to_srgb;
use relume_probe::io::{ReadOptions, WriteOptions, read_image, write_image};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use run::{assert_fails, read_json, relume, s, scratch, stderr};

/// The scene's light at a pixel: a smooth ramp over 8 stops with some texture.
fn scene(x: usize, y: usize) -> [f32; 3] {
    let t = (x as f32 / 96.0) * 8.0 - 5.0;
    let v = t.exp2() * (1.0 + 0.2 * ((y as f32) * 0.3).sin());
    [v, 0.8 * v, 0.6 * v]
}

/// An sRGB photo of the scene at exposure `t`, `bits` deep, as PNG.
fn shoot(path: &Path, t: f32, bits: u8, size: (u32, u32)) {
    let (w, h) = size;
    let code = |v: f32, max: f32| (max * linear_to_srgb((v * t).clamp(0.0, 1.0))).round();
    if bits == 8 {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb(scene(x as usize, y as usize).map(|v| code(v, 255.0) as u8))
        });
        img.save(path).unwrap();
    } else {
        let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(w, h, |x, y| {
            image::Rgb(scene(x as usize, y as usize).map(|v| code(v, 65535.0) as u16))
        });
        img.save(path).unwrap();
    }
}

/// Three photos two stops apart.
fn bracket(dir: &Path, bits: u8) -> Vec<PathBuf> {
    [0.25f32, 1.0, 4.0]
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            let p = dir.join(format!("shot{bits}_{j}.png"));
            shoot(&p, t, bits, (96, 64));
            p
        })
        .collect()
}

fn merge_args<'a>(photos: &'a [PathBuf], out: &'a Path, rest: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["hdr", "merge"];
    args.extend(photos.iter().map(|p| s(p)));
    args.extend(["-o", s(out)]);
    args.extend(rest);
    args
}

#[test]
fn hdr_merge_returns_the_scene_and_reuses_its_saved_response() {
    let dir = scratch("hdr-merge");
    let photos = bracket(&dir, 8);
    let (out, response, report) = (dir.join("merged.exr"), dir.join("camera.json"), dir.join("report.json"));
    // The stripes repeat every 21 rows, which no alignment can tell apart: --no-align.
    let rest = [
        "--exposures",
        "1/4,1,4",
        "--response",
        "srgb",
        "--no-align",
        "--save-response",
        s(&response),
        "--report",
        s(&report),
    ];
    let o = relume(&merge_args(&photos, &out, &rest));
    assert!(o.status.success(), "{}", stderr(&o));
    let merged = read_image(&out, &ReadOptions::default()).unwrap().image;
    // In the longest exposure's value per second: the scene times 4 s over 4 s. Past column
    // 83 the shortest photo clips too.
    let mut worst = 0.0f32;
    for y in 0..64 {
        for x in 0..83 {
            let (m, t) = (merged.get(x, y)[1], scene(x, y)[1]);
            worst = worst.max((m - t).abs() / t);
        }
    }
    assert!(worst < 0.03, "worst {worst}");
    let r = read_json(&report);
    assert_eq!(r["photos"].as_array().unwrap().len(), 3);
    assert_eq!(r["response"]["origin"], "srgb");
    // The saved curve, read back, gives the same image.
    let again = dir.join("again.exr");
    let o = relume(&merge_args(
        &photos,
        &again,
        &["--exposures", "1/4,1,4", "--no-align", "--response", s(&response)],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_image(&again, &ReadOptions::default()).unwrap().image, merged);
}

#[test]
fn linear_16_bit_tiffs_merge_with_the_default_linear_response() {
    let dir = scratch("hdr-tiff");
    // A raw converter's linear TIFFs: codes proportional to light, 16 bits.
    let photos: Vec<PathBuf> = [0.25f32, 1.0, 4.0]
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            let p = dir.join(format!("raw_{j}.tif"));
            let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_fn(96, 64, |x, y| {
                image::Rgb(
                    scene(x as usize, y as usize).map(|v| (65535.0 * (v * t).clamp(0.0, 1.0)).round() as u16),
                )
            });
            img.save(&p).unwrap();
            p
        })
        .collect();
    let (out, report) = (dir.join("merged.exr"), dir.join("report.json"));
    let o =
        relume(&merge_args(&photos, &out, &["--exposures", "1/4,1,4", "--no-align", "--report", s(&report)]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&report)["response"]["origin"], "linear");
    let merged = read_image(&out, &ReadOptions::default()).unwrap().image;
    let worst = (0..64)
        .flat_map(|y| (0..83).map(move |x| (x, y)))
        .map(|(x, y)| (merged.get(x, y)[1] / scene(x, y)[1] - 1.0).abs())
        .fold(0.0f32, f32::max);
    // 16-bit codes: the darkest pixel is an eighth of white in the longest photo, 8000 codes,
    // so rounding is far below this bound.
    assert!(worst < 0.002, "worst {worst}");
}

#[test]
fn bad_brackets_are_refused_by_name_and_write_nothing() {
    let dir = scratch("hdr-bad");
    let photos = bracket(&dir, 8);
    let deep = bracket(&dir, 16);
    let out = dir.join("out.exr");
    let small = dir.join("small.png");
    shoot(&small, 1.0, 8, (48, 32));
    let copy = dir.join("copy.png");
    std::fs::copy(&photos[1], &copy).unwrap();
    let saved = dir.join("camera8.json");
    let o = relume(&merge_args(
        &photos,
        &dir.join("ok.exr"),
        &["--exposures", "1/4,1,4", "--save-response", s(&saved)],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    // Grain of ±40% from pixel to pixel: no 5 × 5 patch is flat, so none can sample the response.
    let grainy: Vec<PathBuf> = [0.25f32, 1.0, 4.0]
        .iter()
        .enumerate()
        .map(|(j, &t)| {
            let p = dir.join(format!("grain_{j}.png"));
            let grain = |x: u32, y: u32| 1.0 + 0.4 * if (x + y).is_multiple_of(2) { 1.0 } else { -1.0 };
            let code = |v: f32| (255.0 * linear_to_srgb((v * t).clamp(0.0, 1.0))).round() as u8;
            let img = image::RgbImage::from_fn(96, 64, |x, y| {
                image::Rgb(scene(x as usize, y as usize).map(|v| code(v * grain(x, y))))
            });
            img.save(&p).unwrap();
            p
        })
        .collect();
    // JPEGs whose EXIF records an exposure of three years: a corrupt tag.
    let absurd_time: Vec<PathBuf> = (0..2)
        .map(|j| {
            let p = dir.join(format!("exif_{j}.jpg"));
            let img = image::RgbImage::from_fn(32, 32, |x, _| image::Rgb([(40 + 60 * j + x) as u8; 3]));
            let mut jpeg = Vec::new();
            img.write_to(&mut std::io::Cursor::new(&mut jpeg), image::ImageFormat::Jpeg).unwrap();
            let mut app1 = b"Exif\0\0".to_vec();
            app1.extend(relume_testkit::files::exif(Some((100_000_000, 1)), None, None));
            let mut segment = vec![0xFF, 0xE1];
            segment.extend(((app1.len() + 2) as u16).to_be_bytes());
            segment.extend(app1);
            jpeg.splice(2..2, segment);
            std::fs::write(&p, jpeg).unwrap();
            p
        })
        .collect();
    let sizes = vec![photos[0].clone(), small.clone()];
    let one = vec![photos[0].clone()];
    let same = vec![photos[1].clone(), copy.clone()];
    let cases: Vec<(Vec<PathBuf>, Vec<&str>, &str, &str)> = vec![
        (sizes, vec!["--exposures", "1,4"], "shot8_0.png", "middle exposure is 48x32"),
        (one, vec!["--exposures", "1"], "bracket", "two exposures or more"),
        (photos.clone(), vec![], "shot8_0.png", "no exposure time in its EXIF; give --exposures"),
        (absurd_time, vec![], "exif_0.jpg", "outside 1e-7 s to 1e6 s (from its EXIF); --exposures"),
        (same, vec!["--exposures", "1,4"], "copy.png", "same pixels"),
        (photos.clone(), vec!["--exposures", "1,1,1"], "bracket", "same exposure"),
        // A slip of the keyboard, whose values would leave f32's range.
        (photos.clone(), vec!["--exposures", "1/4,1,1e300"], "shot8_2.png", "outside 1e-7 s to 1e6 s"),
        (photos.clone(), vec!["--exposures", "1e-7,1,1e6"], "bracket", "span 43 stops"),
        (
            photos.clone(),
            vec!["--exposures", "1/4,1,4", "--samples", "1"],
            "--samples",
            "patches: 2 or more, got 1",
        ),
        // Times in reverse, and two of them swapped, under a recovered and a known response.
        (photos.clone(), vec!["--exposures", "4,1,1/4"], "shot8_0.png", "is 4.0 stops longer"),
        (
            photos.clone(),
            vec!["--exposures", "1/4,4,1", "--response", "srgb"],
            "shot8_1.png",
            "not in the photos' order",
        ),
        (
            grainy.clone(),
            vec!["--exposures", "1/4,1,4"],
            "grain_1.png",
            "only 0 of its 5 × 5 patches are flat",
        ),
        (grainy, vec!["--exposures", "1/4,1,4"], "--response srgb", "--save-response"),
        (
            deep,
            vec!["--exposures", "1/4,1,4", "--response", s(&saved)],
            "camera8.json",
            "for 8-bit codes; these photos are 16-bit",
        ),
    ];
    for (inputs, rest, file, problem) in &cases {
        let o = relume(&merge_args(inputs, &out, rest));
        assert_fails(&o, file, problem);
        assert!(!out.exists(), "{problem}: an output was written");
    }
    // A merge into a .png would clip the light it merged to 8 bits.
    let png = dir.join("merged.png");
    let o = relume(&merge_args(&photos, &png, &["--exposures", "1/4,1,4"]));
    assert_fails(&o, "merged.png", "this output is HDR, which a .png would clip to 8 bits");
    assert!(!png.exists());
}

/// A sky that brightens upward, with a warm sun-like spot: enough structure for a ball.
fn sky() -> Probe {
    let image = HdrImage::from_fn(128, 64, |x, y| {
        let up = 1.0 - y as f32 / 64.0;
        let spot = if (x as i32 - 80).abs() < 6 && (y as i32 - 20).abs() < 4 { 6.0 } else { 0.0 };
        [0.3 + up + spot, 0.35 + up, 0.5 + 1.2 * up]
    });
    Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

/// The ball at `(cx, cy)`, radius `r`, in a striped room, 4×4 samples a pixel.
fn ball_photo(sky: &Probe, (cx, cy, r): (f64, f64, f64)) -> HdrImage {
    HdrImage::from_fn(320, 240, |x, y| {
        let mut sum = [0.0f32; 3];
        for k in 0..16 {
            let (sx, sy) = (x as f64 + (k % 4) as f64 / 4.0 + 0.125, y as f64 + (k / 4) as f64 / 4.0 + 0.125);
            let (a, b) = ((sx - cx) / r, (cy - sy) / r);
            let v = if a * a + b * b <= 1.0 {
                let c = (1.0 - a * a - b * b).sqrt();
                let d = Vec3::new((2.0 * c * a) as f32, (2.0 * c * b) as f32, (2.0 * c * c - 1.0) as f32);
                sky.radiance(Direction::new(d).unwrap())
            } else {
                [0.1 + 0.05 * ((sx * 0.4).sin() as f32); 3]
            };
            for c in 0..3 {
                sum[c] += v[c] / 16.0;
            }
        }
        sum
    })
}

#[test]
fn find_ball_prints_the_crop_that_ball_crop_auto_uses() {
    let dir = scratch("find-ball");
    let photo = dir.join("photo.exr");
    write_image(&photo, &ball_photo(&sky(), (170.4, 118.7, 61.3)), &WriteOptions::default()).unwrap();
    let o = relume(&["probe", "find-ball", s(&photo), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (x, y, radius) =
        (r["centre"][0].as_f64().unwrap(), r["centre"][1].as_f64().unwrap(), r["radius"].as_f64().unwrap());
    assert!((x - 170.4).hypot(y - 118.7) < 0.5 && (radius / 61.3 - 1.0).abs() < 0.005, "{r}");
    let o = relume(&["probe", "info", s(&photo), "--ball-crop", "auto", "--mapping", "mirrorball", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(info["width"], 123, "{info}");
    let wall = dir.join("wall.exr");
    write_image(
        &wall,
        &HdrImage::from_fn(160, 120, |x, _| [0.1 + 0.05 * (x as f32 * 0.4).sin(); 3]),
        &WriteOptions::default(),
    )
    .unwrap();
    let o = relume(&["probe", "find-ball", s(&wall)]);
    assert_fails(&o, "wall.exr", "no mirror ball");
    assert!(stderr(&o).contains("--ball-crop X,Y,W,H"), "{}", stderr(&o));
}

#[test]
fn merge_balls_writes_a_lat_long_probe_and_its_report() {
    let dir = scratch("merge-balls");
    let sky = sky();
    let (a, b, out, report) =
        (dir.join("a.exr"), dir.join("b.exr"), dir.join("probe.exr"), dir.join("r.json"));
    for (path, yaw) in [(&a, 0.0), (&b, 90.0)] {
        let ball = sky.resample(Mapping::MirrorBall, 96, 96, Rotation::yaw_degrees(yaw)).unwrap();
        write_image(path, ball.image(), &WriteOptions::default()).unwrap();
    }
    let o = relume(&[
        "probe",
        "merge-balls",
        s(&a),
        s(&b),
        "--angle",
        "90",
        "--mapping",
        "-o",
        s(&out),
        "--report",
        s(&report),
    ]);
    assert!(!o.status.success(), "an unknown flag is refused");
    let o = relume(&[
        "probe",
        "merge-balls",
        s(&a),
        s(&b),
        "--angle",
        "90",
        "-o",
        s(&out),
        "--report",
        s(&report),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let merged = read_image(&out, &ReadOptions::default()).unwrap().image;
    assert_eq!((merged.width(), merged.height()), (192, 96));
    // The probe itself to an 8-bit .png would be clipped: refused before the merge.
    let png = dir.join("probe.png");
    let o = relume(&["probe", "merge-balls", s(&a), s(&b), "--angle", "90", "-o", s(&png)]);
    assert_fails(&o, "probe.png", "this output is HDR, which a .png would clip to 8 bits");
    assert!(!png.exists());
    let r = read_json(&report);
    assert!(r["disagreement_share"].as_f64().unwrap() < 0.01, "{r}");
    assert_eq!(r["warnings"], serde_json::json!([]), "{r}");
    // View B a stop brighter, and then with a dark band across it (a person): each is a warning.
    let ball = sky.resample(Mapping::MirrorBall, 96, 96, Rotation::yaw_degrees(90.0)).unwrap();
    let doubled = HdrImage::from_fn(96, 96, |x, y| ball.image().get(x, y).map(|c| 2.0 * c));
    let band =
        HdrImage::from_fn(
            96,
            96,
            |x, y| if (40..52).contains(&y) { [0.01; 3] } else { ball.image().get(x, y) },
        );
    for (image, says) in
        [(doubled, "the views differ by 33.3% at the median"), (band, "the views disagree by more than")]
    {
        let other = dir.join("other.exr");
        write_image(&other, &image, &WriteOptions::default()).unwrap();
        let o = relume(&[
            "probe",
            "merge-balls",
            s(&a),
            s(&other),
            "--angle",
            "90",
            "-o",
            s(&dir.join("two.exr")),
        ]);
        assert!(o.status.success() && stderr(&o).contains(says), "{says}: {}", stderr(&o));
    }
    // A full turn and a bit is the views 10° apart, inside each other's camera cone.
    let o = relume(&["probe", "merge-balls", s(&a), s(&b), "--angle", "370", "-o", s(&dir.join("no.exr"))]);
    assert_fails(&o, "370°", "they are 10.0° apart");
    assert!(!dir.join("no.exr").exists());
}
