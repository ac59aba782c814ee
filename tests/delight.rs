//! `relume delight` as a black box: generated scenes whose albedo is known, the independent
//! renderer's bake of Spot, Spot's own texture, the paper's mirror-ball input, and bad input.
//!
//! Radiance textures are forward-rendered here by the test kit's brute-force irradiance, which
//! shares no code with relume.

#[path = "support/run.rs"]
mod run;

use std::path::{Path, PathBuf};

use glam::Vec3;
use relume_probe::io::{self, ReadOptions, WriteOptions};
use relume_probe::{Direction, Geometry, HdrImage, Mapping};
use relume_raster::{LoadOptions, NormalSource, RasterOptions, UvRange, UvRaster, rasterize};
use run::{assert_fails, read_json, relume, s, scratch, stderr, write_obj};

fn read(path: &Path) -> HdrImage {
    io::read_image(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")).image
}

/// A sky with a sun, as a lat-long probe.
fn sky() -> HdrImage {
    let g = Geometry::new(Mapping::LatLong, 128, 64).unwrap();
    let sun = Direction::new(Vec3::new(-0.3, 0.8, 0.5)).unwrap();
    HdrImage::from_fn(128, 64, |x, y| {
        let d = g.pixel_direction(x, y).unwrap();
        let base = if d.y() > 0.0 { [0.6, 0.8, 1.0] } else { [0.3, 0.28, 0.25] };
        base.map(|c| c + if d.angle_to(sun) < 0.08 { 150.0 } else { 0.0 })
    })
}

/// L = ρ·E/π per covered texel, by the test kit's brute force (no relume code) under the
/// lat-long `probe` box-filtered down by `factor`; black elsewhere.
fn forward(raster: &UvRaster, probe: &HdrImage, factor: usize, albedo: &HdrImage) -> HdrImage {
    let (pixels, w, h) =
        relume_testkit::box_downsample(probe.pixels(), probe.width(), probe.height(), factor);
    let normals: Vec<Option<[f32; 3]>> = (0..raster.texels())
        .map(|i| (raster.is_covered(i)).then_some(raster.normal[i]).filter(|n| *n != [0.0; 3]))
        .collect();
    let lit = relume_testkit::brute_force::forward(albedo.pixels(), &normals, (&pixels, w, h));
    HdrImage::new(raster.width, raster.height, lit).unwrap()
}

/// A colour PFM written by hand, since relume's writer refuses non-finite pixels.
fn write_pfm(path: &Path, image: &HdrImage) {
    std::fs::write(path, relume_testkit::files::pfm(image.width(), image.height(), image.pixels())).unwrap();
}

struct Scene {
    dir: PathBuf,
    mesh: PathBuf,
    probe: PathBuf,
    radiance: PathBuf,
    truth: HdrImage,
}

/// A UV sphere with a striped albedo under the sky, forward-rendered at 128 × 64.
fn sphere_scene(name: &str) -> Scene {
    let dir = scratch(name);
    let mesh = relume_raster::uv_sphere(32, 64);
    let mesh_path = dir.join("sphere.obj");
    write_obj(&mesh_path, &mesh);
    let probe_path = dir.join("sky.pfm");
    io::write_image(&probe_path, &sky(), &WriteOptions::default()).unwrap();
    let truth = HdrImage::from_fn(128, 64, |x, y| {
        let stripe = if (x / 16).is_multiple_of(2) { 0.75 } else { 0.25 };
        [stripe, 0.1 + 0.8 * y as f32 / 64.0, 0.5]
    });
    let loaded = relume_raster::load(&mesh_path, &LoadOptions::default()).unwrap();
    let raster = rasterize(&loaded, &RasterOptions { gutter: 0, ..RasterOptions::new(128, 64) }).unwrap();
    let radiance = forward(&raster, &sky(), 1, &truth);
    let radiance_path = dir.join("radiance.exr");
    io::write_image(&radiance_path, &radiance, &WriteOptions::default()).unwrap();
    Scene { dir, mesh: mesh_path, probe: probe_path, radiance: radiance_path, truth }
}

/// Runs `relume delight` on `scene`, writing the albedo to `out` and a report beside it.
fn delight_to(scene: &Scene, out: &Path, extra: &[&str]) -> (std::process::Output, PathBuf) {
    let report = scene.dir.join("report.json");
    let mut args = vec![
        "delight",
        "--mesh",
        s(&scene.mesh),
        "--radiance",
        s(&scene.radiance),
        "--probe",
        s(&scene.probe),
        "-o",
        s(out),
        "--report",
        s(&report),
    ];
    args.extend_from_slice(extra);
    (relume(&args), report)
}

fn delight(scene: &Scene, extra: &[&str]) -> (std::process::Output, PathBuf, PathBuf) {
    let out = scene.dir.join("albedo.exr");
    let (o, report) = delight_to(scene, &out, extra);
    (o, out, report)
}

/// Mean and max relative error over texels with confidence above `min_confidence`.
fn error_where_confident(
    albedo: &HdrImage,
    confidence: &HdrImage,
    truth: &HdrImage,
    min: f32,
) -> (f64, f64, usize) {
    let (mut sum, mut max, mut n) = (0.0f64, 0.0f64, 0);
    for i in 0..truth.pixels().len() {
        if confidence.pixels()[i][0] <= min {
            continue;
        }
        for c in 0..3 {
            let (a, t) = (albedo.pixels()[i][c] as f64, truth.pixels()[i][c] as f64);
            if t > 0.05 {
                let e = (a - t).abs() / t;
                sum += e;
                max = max.max(e);
                n += 1;
            }
        }
    }
    (sum / n.max(1) as f64, max, n)
}

#[test]
fn delight_recovers_a_known_albedo_and_reports_every_documented_key() {
    let scene = sphere_scene("known");
    let conf = scene.dir.join("confidence.exr");
    let png = scene.dir.join("albedo.png");
    let (o, out, report) = delight(&scene, &["--confidence", s(&conf), "--png", s(&png)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&report);
    expect_test::expect_file!["snapshots/delight.json"].assert_eq(&run::redacted(&r, &scene.dir));
    assert!(png.exists());
    let (mean, max, n) = error_where_confident(&read(&out), &read(&conf), &scene.truth, 0.0);
    eprintln!("auto ({}) albedo error: mean {mean:.4}, max {max:.4} over {n}", r["label"]);
    assert!(n > 10_000);
    // auto meets 1% on the mesh's normals; texels between validation normals get slack.
    assert!(mean < 0.005 && max < 0.02, "mean {mean}, max {max}");
}

/// The sample type of each channel in an EXR's header, from the OpenEXR file layout: the
/// `channels` attribute (type `chlist`, then its byte size) lists name\0 and a 32-bit type per
/// channel, 1 for half and 2 for float.
fn exr_sample_types(path: &Path) -> Vec<i32> {
    let bytes = std::fs::read(path).unwrap();
    let key = b"channels\0chlist\0";
    let at = bytes.windows(key.len()).position(|w| w == key).expect("a channels attribute") + key.len() + 4;
    let mut types = Vec::new();
    let mut i = at;
    while bytes[i] != 0 {
        let name_end = i + bytes[i..].iter().position(|b| *b == 0).unwrap();
        types.push(i32::from_le_bytes(bytes[name_end + 1..name_end + 5].try_into().unwrap()));
        // name\0, type, pLinear and 3 reserved bytes, x and y sampling.
        i = name_end + 1 + 4 + 4 + 8;
    }
    types
}

#[test]
fn the_albedo_is_written_as_half_unless_float_is_asked_for() {
    let scene = sphere_scene("pixel_type");
    let (o, half, _) = delight(&scene, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(exr_sample_types(&half), [1, 1, 1]);
    let float = scene.dir.join("albedo_float.exr");
    let (o, _) = delight_to(&scene, &float, &["--pixel-type", "float"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(exr_sample_types(&float), [2, 2, 2]);
    // Half keeps each value within its 11-bit significand.
    for (h, f) in read(&half).pixels().iter().zip(read(&float).pixels()) {
        for c in 0..3 {
            assert!((h[c] - f[c]).abs() <= f[c].abs() / 2048.0 + 1e-7, "{h:?} {f:?}");
        }
    }
}

#[test]
fn an_ldr_texture_is_srgb_decoded_and_its_clipped_texels_are_not_solved() {
    let scene = sphere_scene("ldr");
    // Scale radiance into [0, 1] as a camera would, saturating the brightest part.
    let mut ldr = read(&scene.radiance);
    ldr.scale([1.6; 3]);
    let png = scene.dir.join("radiance.png");
    io::write_image(
        &png,
        &ldr,
        &WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..Default::default() },
    )
    .unwrap();
    let clipped = read(&png).pixels().iter().filter(|p| p.iter().any(|c| *c >= 1.0)).count();
    assert!(clipped > 100, "{clipped}");
    let codes = read(&png);
    let scene = Scene { radiance: png, ..scene };
    let conf = scene.dir.join("confidence.exr");
    let (o, out, report) =
        delight(&scene, &["--scale", "0.625", "--confidence", s(&conf), "--pixel-type", "float"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&report);
    let counted = r["texels"]["clipped"].as_u64().unwrap() as usize;
    assert!(counted > 0 && counted <= clipped, "{counted} of {clipped}");
    // Each solved channel comes back within its 8-bit quantisation: an sRGB code c is a half step
    // of about 1.2/(c + 14) relative in linear radiance (dL/L = 2.4 dc/(c + 14)), plus auto's 1%.
    let (albedo, confidence) = (read(&out), read(&conf));
    let mut checked = 0;
    for i in 0..albedo.pixels().len() {
        if confidence.pixels()[i][0] <= 0.0 {
            continue;
        }
        for c in 0..3 {
            let code = (relume_probe::color::linear_to_srgb(codes.pixels()[i][c]) * 255.0).round();
            let (a, t) = (albedo.pixels()[i][c], scene.truth.pixels()[i][c]);
            if code >= 32.0 && t > 0.05 {
                let bound = 1.2 / (code + 14.0) + 0.011;
                assert!((a - t).abs() / t <= bound, "texel {i} channel {c}: {a} vs {t}, code {code}");
                checked += 1;
            }
        }
    }
    assert!(checked > 10_000, "{checked}");
}

#[test]
fn calibration_reports_the_scale_that_fixes_an_unknown_exposure() {
    let scene = sphere_scene("calibrate");
    // Left quarter of the texture: 0.75 in red (the first stripe). The capture is 2 stops dark.
    let mask = HdrImage::from_fn(128, 64, |x, _| if x < 16 { [1.0; 3] } else { [0.0; 3] });
    let mask_path = scene.dir.join("mask.png");
    io::write_image(
        &mask_path,
        &mask,
        &WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..Default::default() },
    )
    .unwrap();
    let value = {
        let t = scene.truth.get(0, 32);
        relume_probe::luminance(t).to_string()
    };
    let (o, _, report) = delight(
        &scene,
        &["--texture-exposure", "-2", "--reference-albedo", &value, "--reference-mask", s(&mask_path)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let scale = read_json(&report)["scale"].as_f64().unwrap();
    // The mask holds a vertical ramp in green, so its median is the middle row's value: the
    // scale comes back within the ramp's step of 4.
    assert!((scale - 4.0).abs() < 0.1, "{scale}");
    // A mask of another size is refused, naming it.
    let small = scene.dir.join("small.png");
    io::write_image(&small, &HdrImage::filled(8, 8, [1.0; 3]), &WriteOptions::default()).unwrap();
    let (o, _, _) = delight(&scene, &["--reference-albedo", "0.5", "--reference-mask", s(&small)]);
    assert_fails(&o, "small.png", "8x8");
    // A mask with nothing solved under it names itself and says what it covers.
    let black = scene.dir.join("black.png");
    io::write_image(&black, &HdrImage::filled(128, 64, [0.0; 3]), &WriteOptions::default()).unwrap();
    let (o, _, _) = delight(&scene, &["--reference-albedo", "0.5", "--reference-mask", s(&black)]);
    assert_fails(&o, "black.png", "the reference mask covers no texel: nothing in it is white");
    let reference = ["--reference-albedo", "0.5", "--reference-mask", s(&mask_path)];
    let (o, _, _) = delight(&scene, &[&reference[..], &["--irradiance-floor", "0.999"]].concat());
    assert_fails(
        &o,
        "mask.png",
        "the reference mask covers 1024 texels, and none is solved: 16 outside the mesh's UVs, 1008 under the irradiance floor",
    );
}

#[test]
fn albedo_above_one_is_flagged_and_clamped_only_with_clamp() {
    let scene = sphere_scene("above");
    let (o, out, report) = delight(&scene, &["--scale", "3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&report);
    assert!(r["texels"]["albedo_above_one"].as_u64().unwrap() > 1000);
    assert!(stderr(&o).contains("above 1"), "{}", stderr(&o));
    assert!(read(&out).pixels().iter().any(|p| p[0] > 1.5));
    let (o, out, _) = delight(&scene, &["--scale", "3", "--clamp"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(read(&out).pixels().iter().all(|p| p.iter().all(|c| *c <= 1.0)));
}

#[test]
fn no_fill_leaves_unsolvable_texels_black() {
    let scene = sphere_scene("nofill");
    // A floor of 60% of the brightest E makes the sphere's shaded side unsolvable.
    let (o, out, report) = delight(&scene, &["--irradiance-floor", "0.6", "--no-fill", "--gutter", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&report);
    let below = r["texels"]["below_floor"].as_u64().unwrap() as usize;
    assert!(below > 1000, "{below}");
    let black = read(&out).pixels().iter().filter(|p| **p == [0.0; 3]).count();
    let empty = 128 * 64 - r["texels"]["covered"].as_u64().unwrap() as usize;
    assert_eq!(black, below + empty);
    let (o, out, _) = delight(&scene, &["--irradiance-floor", "0.6", "--gutter", "0"]);
    assert!(o.status.success());
    let black = read(&out).pixels().iter().filter(|p| **p == [0.0; 3]).count();
    assert_eq!(black, empty);
    // A floor above every texel's E: nothing is solved, so nothing can be filled, and the run
    // says so rather than that the rest were filled from their neighbours.
    let (o, out, _) = delight(&scene, &["--irradiance-floor", "0.999999", "--gutter", "0"]);
    assert!(o.status.success() && read(&out).pixels().iter().all(|p| *p == [0.0; 3]));
    assert!(stderr(&o).contains("no covered texel could be solved"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("filled from their neighbours"), "{}", stderr(&o));
}

#[test]
fn bad_inputs_are_clear_errors_and_leave_no_output() {
    let scene = sphere_scene("bad");
    // A mesh without UVs.
    let no_uv = scene.dir.join("no_uv.obj");
    std::fs::write(&no_uv, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let without_uvs = Scene { mesh: no_uv, ..sphere_scene("bad-uv") };
    let (o, out, _) = delight(&without_uvs, &[]);
    assert_fails(&o, "no_uv.obj", "UV");
    assert!(!out.exists());
    // NaN in the texture, unless sanitized.
    let mut nan = read(&scene.radiance);
    nan.set(5, 7, [f32::NAN, 0.0, 0.0]);
    let nan_path = scene.dir.join("nan.pfm");
    write_pfm(&nan_path, &nan);
    let with_nan = Scene { radiance: nan_path.clone(), ..sphere_scene("bad-nan") };
    let (o, out, _) = delight(&with_nan, &[]);
    assert_fails(&o, "nan.pfm", "NaN");
    assert!(!out.exists());
    let (o, _, _) = delight(&with_nan, &["--sanitize"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A truncated texture.
    let bytes = std::fs::read(&scene.radiance).unwrap();
    let cut = scene.dir.join("cut.exr");
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap();
    let truncated = Scene { radiance: cut, ..sphere_scene("bad-cut") };
    let (o, _, _) = delight(&truncated, &[]);
    assert_fails(&o, "cut.exr", "truncated EXR");
    // The output may not be an input.
    let (o, _) = delight_to(&scene, &scene.radiance, &[]);
    assert_fails(&o, "radiance.exr", "overwrite");
    // Absurd sizes are refused before decoding, and a 1×1 texture cannot be solved.
    let (o, _, _) = delight(&scene, &["--max-pixels", "1000"]);
    assert_fails(&o, "radiance.exr", "limit");
    let tiny_path = scene.dir.join("tiny.exr");
    io::write_image(&tiny_path, &HdrImage::filled(1, 1, [0.5; 3]), &WriteOptions::default()).unwrap();
    let tiny = Scene { radiance: tiny_path, ..sphere_scene("bad-tiny") };
    let (o, _, _) = delight(&tiny, &[]);
    assert_fails(&o, "tiny.exr", "too small");
    // A probe with NaN is refused, naming the probe.
    let mut bad_probe = sky();
    bad_probe.set(1, 1, [f32::INFINITY; 3]);
    let bad_probe_path = scene.dir.join("bad_probe.pfm");
    write_pfm(&bad_probe_path, &bad_probe);
    let with_bad_probe = Scene { probe: bad_probe_path, ..sphere_scene("bad-probe") };
    let (o, _, _) = delight(&with_bad_probe, &[]);
    assert_fails(&o, "bad_probe.pfm", "Inf");
}

/// The floor's and the wall's true albedos in `paged_scene`.
const FLOOR: [f32; 3] = [0.7, 0.6, 0.5];
const WALL: [f32; 3] = [0.5, 0.6, 0.8];

/// A floor and a wall that light each other, once in one texture and once a page each, their
/// albedo, a sky bright above, and their capture, relit in one texture and cut in pages.
struct PagedScene {
    dir: PathBuf,
    one_obj: PathBuf,
    two_obj: PathBuf,
    albedo: PathBuf,
    sky_path: PathBuf,
    captured: PathBuf,
    /// `floor=FILE` and `wall=FILE`, as `--page` takes them.
    halves: [String; 2],
}

fn paged_scene(name: &str) -> PagedScene {
    let dir = scratch(name);
    // The floor and the wall once in one texture, once a page each.
    let (one_obj, two_obj) = run::floor_and_wall(&dir);
    let (floor, wall) = (FLOOR, WALL);
    let albedo = dir.join("albedo.pfm");
    write_pfm(&albedo, &HdrImage::from_fn(64, 32, |x, _| if x < 32 { floor } else { wall }));
    let sky_path = dir.join("sky.pfm");
    write_pfm(&sky_path, &HdrImage::from_fn(64, 32, |_, y| if y < 16 { [2.0; 3] } else { [0.2; 3] }));
    // The capture: relit with the mesh's shadows and all its bounces, then cut into pages.
    let captured = dir.join("captured.pfm");
    let o = relume(&[
        "relight",
        "--mesh",
        s(&one_obj),
        "--albedo",
        s(&albedo),
        "--probe",
        s(&sky_path),
        "-o",
        s(&captured),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let capture = read(&captured);
    let halves = ["floor", "wall"].map(|name| {
        let path = dir.join(format!("{name}.pfm"));
        let left = if name == "floor" { 0 } else { 32 };
        write_pfm(&path, &HdrImage::from_fn(32, 32, |x, y| capture.get(left + x, y)));
        format!("{name}={}", s(&path))
    });
    PagedScene { dir, one_obj, two_obj, albedo, sky_path, captured, halves }
}

/// `relume delight` of `scene`'s two pages under its sky, with `extra` flags.
fn delight_pages(scene: &PagedScene, extra: &[&str]) -> std::process::Output {
    let mut args = vec!["delight", "--mesh", s(&scene.two_obj), "--page", &scene.halves[0], "--page"];
    args.extend([scene.halves[1].as_str(), "--probe", s(&scene.sky_path)]);
    args.extend_from_slice(extra);
    relume(&args)
}

#[test]
fn a_page_mostly_unsolved_is_named_where_the_totals_hide_it() {
    let scene = paged_scene("delight-dim-page");
    // A floor at 80% of the brightest irradiance leaves the wall, lit from half the sky, with
    // no texel solved: the totals say half, the page says which (measured: the floor 654 of
    // 676 valid, the wall none).
    let dim = scene.dir.join("dim.exr");
    let o = delight_pages(&scene, &["--irradiance-floor", "0.8", "-o", s(&dim)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: page wall: no covered texel could be solved")
            && !stderr(&o).contains("page floor: only"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn several_pages_are_solved_at_once_and_written_a_file_each() {
    let scene = paged_scene("delight-pages");
    let PagedScene { dir, one_obj, albedo, sky_path, captured, .. } = &scene;
    let (floor, wall) = (FLOOR, WALL);
    let (out, report, glb) = (dir.join("out.exr"), dir.join("report.json"), dir.join("out.glb"));
    let o = delight_pages(
        &scene,
        &[
            "-o",
            s(&out),
            "--png",
            s(&dir.join("out.png")),
            "--confidence",
            s(&dir.join("conf.exr")),
            "--glb",
            s(&glb),
            "--report",
            s(&report),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stderr(&o);
    assert!(said.contains("-> "), "{said}");
    for name in
        ["out_floor.exr", "out_wall.exr", "out_floor.png", "out_wall.png", "conf_floor.exr", "conf_wall.exr"]
    {
        assert!(dir.join(name).exists(), "{name} is missing");
    }
    assert!(!out.exists(), "the pages' outputs are named per page");
    // The one texture solved whole, the path the bakes of Mitsuba check.
    let whole = dir.join("whole.exr");
    let o = relume(&[
        "delight",
        "--mesh",
        s(one_obj),
        "--radiance",
        s(captured),
        "--probe",
        s(sky_path),
        "-o",
        s(&whole),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let whole = read(&whole);
    // Each page's albedo, where its faces cover it, is the whole solve's, with the light of the
    // other page taken away as there; and near the truth on average.
    for (k, (name, truth)) in [("floor", floor), ("wall", wall)].into_iter().enumerate() {
        let (albedo, conf) =
            (read(&dir.join(format!("out_{name}.exr"))), read(&dir.join(format!("conf_{name}.exr"))));
        let (mut n, mut worst, mut sum) = (0, 0.0f32, [0.0f32; 3]);
        for (i, (a, c)) in albedo.pixels().iter().zip(conf.pixels()).enumerate() {
            if c[0] > 0.99 {
                let w = whole.get(32 * k + i % 32, i / 32);
                worst = (0..3).map(|c| (a[c] - w[c]).abs()).fold(worst, f32::max);
                (0..3).for_each(|c| sum[c] += a[c]);
                n += 1;
            }
        }
        assert!(n > 500, "{name}: {n} texels");
        // Each page lies in the atlas as in the one texture, on the grids of the visibility
        // pass and of the gather points: measured 0.
        assert!(worst < 1e-4, "{name}: {worst} from the whole solve");
        assert!((0..3).all(|c| (sum[c] / n as f32 - truth[c]).abs() < 2e-3), "{name}: mean {sum:?} over {n}");
    }
    let r = read_json(&report);
    let pages: Vec<(&str, u64)> = r["pages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["page"].as_str().unwrap(), p["width"].as_u64().unwrap()))
        .collect();
    assert_eq!(pages, [("floor", 32), ("wall", 32)]);
    // Each page's counts and albedo are its own: every texel of both is lit, and each page's
    // mean is its truth (measured within 3e-6).
    for (page, (name, truth)) in r["pages"].as_array().unwrap().iter().zip([("floor", floor), ("wall", wall)])
    {
        let texels = &page["texels"];
        assert!(texels["covered"].as_u64().unwrap() > 500 && texels["valid"] == texels["covered"], "{page}");
        let mean = page["albedo"]["mean"].as_array().unwrap();
        assert!((0..3).all(|c| (mean[c].as_f64().unwrap() as f32 - truth[c]).abs() < 1e-3), "{name}: {page}");
        let line =
            format!("page {name}: {} of {} texels valid; albedo mean", texels["valid"], texels["covered"]);
        assert!(said.contains(&line), "{line} in {said}");
    }
    // The asset holds both pages, each with its own material.
    let gltf = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).unwrap_or_else(|e| panic!("{e}"));
    let materials: Vec<Option<&str>> = gltf.document.materials().map(|m| m.name()).collect();
    assert_eq!(materials, [Some("floor"), Some("wall")]);
    // A glTF whose materials each have a name and a texture is solved page by page, without
    // a flag: here the asset just written, its diffuse maps taken as the capture.
    let again = dir.join("again.exr");
    let o = relume(&[
        "delight",
        "--mesh",
        s(&glb),
        "--radiance",
        s(&glb),
        "--probe",
        s(sky_path),
        "-o",
        s(&again),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("again_floor.exr").exists() && dir.join("again_wall.exr").exists(), "{}", stderr(&o));
    // An emission is one texture's: with several pages it is refused, and nothing is written.
    let never = dir.join("never.exr");
    let o = relume(&[
        "delight",
        "--mesh",
        s(&glb),
        "--radiance",
        s(&glb),
        "--emission",
        s(albedo),
        "--probe",
        s(sky_path),
        "-o",
        s(&never),
    ]);
    assert_fails(
        &o,
        "out.glb",
        "its 2 pages are solved at once, and --emission and --reference-mask are one texture's",
    );
    assert!(!dir.join("never_floor.exr").exists() && !never.exists());
}

/// Mean and 95th percentile of the relative albedo error of `relume delight --visibility V
/// --interreflection I` on one of Mitsuba's bakes of Spot, over interior texels (mask 1) with
/// true albedo above 0.05.
fn delight_bake(
    radiance: &str,
    (visibility, interreflection): (&str, &str),
    name: &str,
) -> Option<(f64, f64)> {
    let dir = relume_testkit::shared("refs/bake/spot")?;
    let probe = relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr")?;
    let work = scratch(name);
    let (out, conf) = (work.join("albedo.exr"), work.join("confidence.exr"));
    let o = relume(&[
        "delight",
        "--mesh",
        s(&dir.join("mesh_used.obj")),
        "--normals",
        "file",
        "--radiance",
        s(&dir.join(radiance)),
        "--probe",
        s(&probe),
        "-o",
        s(&out),
        "--confidence",
        s(&conf),
        "--report",
        s(&work.join("report.json")),
        "--visibility",
        visibility,
        "--interreflection",
        interreflection,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (albedo, truth, mask) =
        (read(&out), read(&dir.join("texel_albedo.exr")), read(&dir.join("texel_mask.exr")));
    let mut interior = read(&conf);
    for (c, m) in interior.pixels_mut().iter_mut().zip(mask.pixels()) {
        if m[0] < 0.999 {
            *c = [0.0; 3];
        }
    }
    let errors = relative_errors(&albedo, &interior, &truth);
    assert!(errors.len() > 100_000, "{}", errors.len());
    let (mean, p95) = (errors.iter().sum::<f64>() / errors.len() as f64, errors[errors.len() * 95 / 100]);
    let report = read_json(&work.join("report.json"));
    eprintln!(
        "{radiance} --visibility {visibility} --interreflection {interreflection}: {} — albedo error mean {mean:.4}, p95 {p95:.4}; {}; {}",
        report["label"], report["visibility"]["verdict"], report["interreflection"]["verdict"]
    );
    Some((mean, p95))
}

/// Sorted |ρ − ρ_true| / ρ_true where `weight` is positive and the truth above 0.05.
fn relative_errors(albedo: &HdrImage, weight: &HdrImage, truth: &HdrImage) -> Vec<f64> {
    let mut errors = Vec::new();
    for i in 0..albedo.pixels().len() {
        if weight.pixels()[i][0] <= 0.0 {
            continue;
        }
        for c in 0..3 {
            let t = truth.pixels()[i][c];
            if t > 0.05 {
                errors.push(((albedo.pixels()[i][c] - t) / t).abs() as f64);
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    errors
}

#[test]
fn delighting_mitsubas_unshadowed_bake_recovers_the_true_albedo() {
    // The bake has the paper's model: no shadows, so no visibility.
    let Some((mean, _)) = delight_bake("kiara_1_dawn_novis_L.exr", ("off", "off"), "bake-novis") else {
        return;
    };
    // The bar; the bake's own noise is about 0.5%.
    assert!(mean < 0.015, "{mean}");
}

#[test]
fn delighting_the_shadowed_bake_measures_what_the_no_shadow_assumption_costs() {
    let Some((clean, _)) = delight_bake("kiara_1_dawn_novis_L.exr", ("off", "off"), "bake-clean") else {
        return;
    };
    let Some((shadowed, _)) = delight_bake("kiara_1_dawn_vis_L.exr", ("off", "off"), "bake-vis") else {
        return;
    };
    eprintln!("self-shadowing ignored: albedo mean error {shadowed:.4} against {clean:.4} without shadows");
    assert!(shadowed > 3.0 * clean, "{shadowed} vs {clean}");
}

#[test]
fn delighting_the_shadowed_bake_with_visibility_recovers_the_true_albedo() {
    // The bake has direct light only: no interreflection.
    let Some((mean, p95)) = delight_bake("kiara_1_dawn_vis_L.exr", ("on", "off"), "bake-vis-on") else {
        return;
    };
    // Issue 14's bars against Mitsuba's shadowed bake: 2% mean and 5% p95 (the paper's model
    // is off by about 10% and 45%). Measured: 1.1% and 3.7%.
    assert!(mean < 0.02 && p95 < 0.05, "mean {mean}, p95 {p95}");
    // auto decides the same texels by bound or rays, and meets the same bars.
    let Some((mean, p95)) = delight_bake("kiara_1_dawn_vis_L.exr", ("auto", "off"), "bake-vis-auto") else {
        return;
    };
    assert!(mean < 0.02 && p95 < 0.05, "auto: mean {mean}, p95 {p95}");
}

#[test]
fn delighting_the_bake_with_all_bounces_recovers_the_albedo_only_with_the_captured_interreflection() {
    let gi = "kiara_1_dawn_gi_L.exr";
    let Some((mean, p95)) = delight_bake(gi, ("on", "captured"), "bake-gi") else { return };
    // Issue 15's bars against Mitsuba's bake with all bounces: 2% mean and 5% p95. Measured
    // 1.0% and 3.6%.
    assert!(mean < 0.02 && p95 < 0.05, "mean {mean}, p95 {p95}");
    // Without it the creases come out too bright: measured 15% mean and 46% p95.
    let Some((off, off_p95)) = delight_bake(gi, ("on", "off"), "bake-gi-off") else { return };
    assert!(off > 5.0 * mean && off_p95 > 5.0 * p95, "off: {off} {off_p95}");
    // The direct-only bake has no bounced light to take away: captured interreflection now
    // underestimates the creases, as the physics says (measured 6.9% mean).
    let Some((vis, _)) = delight_bake("kiara_1_dawn_vis_L.exr", ("on", "captured"), "bake-vis-gi") else {
        return;
    };
    assert!(vis > 3.0 * mean, "{vis} vs {mean}");
}

/// Mitsuba's bake of Spot with all bounces, its mesh cut in two texture pages at x = 0 (the
/// left and right halves, the same texture for both): the albedo error of solving both pages at
/// once, and of solving each alone as `--material` does, over the interior texels of each
/// page, with the error of the mesh solved whole.
fn delight_bake_in_pages(name: &str) -> Option<[(f64, f64); 3]> {
    let dir = relume_testkit::shared("refs/bake/spot")?;
    let probe = relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr")?;
    let work = scratch(name);
    let paged = work.join("paged.obj");
    run::cut_at_x(&dir.join("mesh_used.obj"), &paged);
    let bake = dir.join("kiara_1_dawn_gi_L.exr");
    let run = |tag: &str, mesh: &Path, texture: &[&str]| {
        let (out, conf) = (work.join(format!("{tag}.exr")), work.join(format!("{tag}_c.exr")));
        let base = ["delight", "--mesh", s(mesh), "--normals", "file", "--probe", s(&probe)];
        let tail =
            ["-o", s(&out), "--confidence", s(&conf), "--visibility", "on", "--interreflection", "captured"];
        let o = relume(&[&base[..], texture, &tail[..]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let pages = [format!("left={}", s(&bake)), format!("right={}", s(&bake))];
    run("whole", &dir.join("mesh_used.obj"), &["--radiance", s(&bake)]);
    run("paged", &paged, &["--page", &pages[0], "--page", &pages[1]]);
    run("apart_left", &paged, &["--material", "left", "--radiance", s(&bake)]);
    run("apart_right", &paged, &["--material", "right", "--radiance", s(&bake)]);
    let (truth, mask) = (read(&dir.join("texel_albedo.exr")), read(&dir.join("texel_mask.exr")));
    let error = |outputs: &[(&str, &str)]| {
        let mut errors = Vec::new();
        for (albedo, conf) in outputs {
            let mut interior = read(&work.join(conf));
            for (c, m) in interior.pixels_mut().iter_mut().zip(mask.pixels()) {
                if m[0] < 0.999 {
                    *c = [0.0; 3];
                }
            }
            errors.extend(relative_errors(&read(&work.join(albedo)), &interior, &truth));
        }
        errors.sort_by(f64::total_cmp);
        (errors.iter().sum::<f64>() / errors.len() as f64, errors[errors.len() * 95 / 100])
    };
    let whole = error(&[("whole.exr", "whole_c.exr")]);
    let together = error(&[("paged_left.exr", "paged_c_left.exr"), ("paged_right.exr", "paged_c_right.exr")]);
    let apart = error(&[("apart_left.exr", "apart_left_c.exr"), ("apart_right.exr", "apart_right_c.exr")]);
    Some([whole, together, apart])
}

#[test]
fn pages_solved_at_once_take_the_light_they_throw_on_each_other_as_the_whole_mesh_does() {
    let Some([whole, together, apart]) = delight_bake_in_pages("bake-pages") else { return };
    eprintln!(
        "Spot in two pages against Mitsuba's bake with all bounces: albedo error mean {:.4}, p95 {:.4} solved at once; {:.4}, {:.4} whole; {:.4}, {:.4} a page at a time",
        together.0, together.1, whole.0, whole.1, apart.0, apart.1
    );
    // Issue 15's bars, which the whole mesh meets; and the whole mesh's error, to a tenth of
    // a percent (measured: 1.01% and 3.60%, against 1.01% and 3.59%).
    assert!(together.0 < 0.02 && together.1 < 0.05, "{together:?}");
    assert!(
        (together.0 - whole.0).abs() < 1e-3 && (together.1 - whole.1).abs() < 2e-3,
        "{together:?} against {whole:?}"
    );
    // A page at a time reads no light from the other page (measured: 2.31% and 9.49%).
    assert!(apart.0 > 1.5 * together.0 && apart.1 > 1.5 * together.1, "{apart:?}");
}

/// Spot with its own texture as the true albedo, forward-rendered under `probe` at 512².
fn spot_scene(probe_rel: &str, name: &str) -> Option<Scene> {
    let obj = relume_testkit::shared("meshes/spot/spot_triangulated.obj")?;
    let texture = relume_testkit::shared("meshes/spot/spot_texture.png")?;
    let probe_path = relume_testkit::shared(probe_rel)?;
    let dir = scratch(name);
    let full = read(&texture);
    // Box-average the 1024² texture to 512²; the solve sees exactly this albedo.
    let (half, w, h) = relume_testkit::box_downsample(full.pixels(), full.width(), full.height(), 2);
    let truth = HdrImage::new(w, h, half).unwrap();
    let mesh =
        relume_raster::load(&obj, &LoadOptions { normals: NormalSource::Smooth, ..LoadOptions::default() })
            .unwrap();
    let raster = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: UvRange::Wrap, ..RasterOptions::new(512, 512) },
    )
    .unwrap();
    // A 256 × 128 sky: the brute force over every texel stays quick.
    let radiance = forward(&raster, &read(&probe_path), 4, &truth);
    let radiance_path = dir.join("spot_radiance.exr");
    io::write_image(&radiance_path, &radiance, &WriteOptions::default()).unwrap();
    Some(Scene { dir, mesh: obj, probe: probe_path, radiance: radiance_path, truth })
}

#[test]
fn spot_round_trips_through_delight_within_one_percent() {
    let Some(scene) = spot_scene("probes/polyhaven_1k/kiara_1_dawn_1k.hdr", "spot") else { return };
    let conf = scene.dir.join("confidence.exr");
    // The forward render has no shadows: the paper's model.
    let extra = ["--normals", "smooth", "--confidence", s(&conf), "--visibility", "off"];
    let (o, out, report) = delight(&scene, &extra);
    assert!(o.status.success(), "{}", stderr(&o));
    let albedo = read(&out);
    let (mean, max, n) = error_where_confident(&albedo, &read(&conf), &scene.truth, 0.0);
    eprintln!("Spot round trip ({}): mean {mean:.5}, max {max:.4} over {n}", read_json(&report)["label"]);
    assert!(mean < 0.01, "{mean}");
    // Where the truth is in [0, 1], so is the answer (within the tolerance).
    let confidence = read(&conf);
    for i in 0..albedo.pixels().len() {
        if confidence.pixels()[i][0] > 0.0 {
            assert!(albedo.pixels()[i].iter().all(|c| (0.0..=1.01).contains(c)), "{:?}", albedo.pixels()[i]);
        }
    }
}

#[test]
fn a_mirror_ball_made_with_probe_convert_gives_the_same_albedo() {
    let Some(scene) = spot_scene("probes/polyhaven_1k/kiara_1_dawn_1k.hdr", "spot-ball") else { return };
    let ball = scene.dir.join("ball.exr");
    let o =
        relume(&["probe", "convert", s(&scene.probe), "--to", "mirrorball", "--size", "512", "-o", s(&ball)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let conf_ll = scene.dir.join("conf_ll.exr");
    let (o, out, _) =
        delight(&scene, &["--normals", "smooth", "--confidence", s(&conf_ll), "--visibility", "off"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let from_latlong = read(&out);
    let ball_scene = Scene { probe: ball, ..scene };
    let conf = ball_scene.dir.join("conf_ball.exr");
    let (o, out, report) = delight(
        &ball_scene,
        &["--mapping", "mirrorball", "--normals", "smooth", "--confidence", s(&conf), "--visibility", "off"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&report);
    assert!(r["mirror_ball_rim"]["mean_share"].is_number(), "{r}");
    let (from_ball, confidence) = (read(&out), read(&conf));
    // Where the rim contributes little (confidence within 10% of the lat-long one's), the two
    // agree to the tolerance; where it dominates, the confidence says so.
    let latlong_conf = read(&conf_ll);
    let (mut sum, mut n, mut low) = (0.0f64, 0, 0);
    for i in 0..from_ball.pixels().len() {
        let (c, cl) = (confidence.pixels()[i][0], latlong_conf.pixels()[i][0]);
        if cl <= 0.0 {
            continue;
        }
        if c < 0.9 * cl {
            low += 1;
            continue;
        }
        for ch in 0..3 {
            let (a, b) = (from_ball.pixels()[i][ch] as f64, from_latlong.pixels()[i][ch] as f64);
            if b > 0.05 {
                sum += (a - b).abs() / b;
                n += 1;
            }
        }
    }
    let mean = sum / n.max(1) as f64;
    eprintln!("mirror ball vs lat-long: mean {mean:.4} over {n}; {low} texels with lower rim confidence");
    assert!(n > 50_000 && mean < 0.01, "mean {mean} over {n}");
}
