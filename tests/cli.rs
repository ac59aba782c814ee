//! The `relume` binary as a black box: reports, conversions and bad input.

#[path = "support/run.rs"]
mod run;

use run::{assert_fails, read_json, relume, s, scratch, stderr};

use std::path::{Path, PathBuf};

use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, Geometry, HdrImage, Mapping};
use serde_json::Value;

fn info_json(path: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["probe", "info", s(path), "--json"];
    args.extend_from_slice(extra);
    let o = relume(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [a[0].as_f64().unwrap(), a[1].as_f64().unwrap(), a[2].as_f64().unwrap()]
}

fn write(path: &Path, img: &HdrImage) {
    io::write_image(path, img, &WriteOptions::default()).unwrap();
}

#[test]
fn info_reports_the_documented_keys() {
    let dir = scratch("keys");
    let path = dir.join("sky.pfm");
    write(&path, &HdrImage::filled(64, 32, [1.0, 2.0, 3.0]));
    let v = info_json(&path, &[]);
    expect_test::expect_file!["snapshots/probe_info.json"].assert_eq(&run::redacted(&v, &dir));
    // A constant probe L has power 4πL.
    let power = vec3(&v["power"]);
    assert!((power[2] - 12.0 * std::f64::consts::PI).abs() < 1e-4);
}

#[test]
fn info_finds_a_bright_texel_in_every_mapping() {
    let dir = scratch("bright");
    let target = Direction::new(glam::Vec3::new(-0.4, 0.3, 0.87)).unwrap();
    for mapping in Mapping::ALL {
        let (w, h) = mapping.size_for(48);
        let g = Geometry::new(mapping, w, h).unwrap();
        let (x, y) = g.pixel_of(target);
        let mut img = HdrImage::filled(w, h, [0.1; 3]);
        img.set(x, y, [500.0; 3]);
        let name = mapping.name();
        let (file, arg) = if mapping == Mapping::CubeFaces {
            for (i, f) in relume_probe::mapping::FACE_NAMES.iter().enumerate() {
                let face = HdrImage::new(w, w, img.pixels()[i * w * w..(i + 1) * w * w].to_vec()).unwrap();
                write(&dir.join(format!("faces_{f}.exr")), &face);
            }
            (dir.join("faces_{face}.exr"), name)
        } else {
            let file = dir.join(format!("{name}.exr"));
            write(&file, &img);
            (file, name)
        };
        let v = info_json(&file, &["--mapping", arg]);
        let d = vec3(&v["brightest_direction"]);
        let cos = d[0] * target.x() as f64 + d[1] * target.y() as f64 + d[2] * target.z() as f64;
        assert!(cos > 0.995, "{name}: {d:?}");
    }
}

#[test]
fn convert_conserves_power_and_constants() {
    let dir = scratch("convert");
    let src = dir.join("const.hdr");
    // A value RGBE stores exactly.
    write(&src, &HdrImage::filled(128, 64, [0.5, 0.25, 1.0]));
    let mut prev = src.clone();
    let mut prev_mapping = "latlong";
    for (to, size, ext) in [
        ("mirrorball", "64", "exr"),
        ("cube-cross-h", "24", "pfm"),
        ("angular", "80", "exr"),
        ("cube-strip", "16", "hdr"),
        ("latlong", "64x32", "exr"),
    ] {
        let out = dir.join(format!("{to}.{ext}"));
        let o = relume(&[
            "probe",
            "convert",
            s(&prev),
            "--mapping",
            prev_mapping,
            "-o",
            s(&out),
            "--to",
            to,
            "--size",
            size,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v = info_json(&out, &["--mapping", to]);
        let (min, max) = (vec3(&v["min"]), vec3(&v["max"]));
        for (c, want) in [0.5, 0.25, 1.0].iter().enumerate() {
            // RGBE steps are max/128 and decode at the step centre: here at most 1/256 off.
            assert!((min[c] - want).abs() < 5e-3 && (max[c] - want).abs() < 5e-3, "{to}: {min:?} {max:?}");
        }
        prev = out;
        prev_mapping = to;
    }
}

fn assert_power_kept(src: &Path, dir: &Path, cases: &[(&str, &str)], tol: f64) {
    let before = vec3(&info_json(src, &[])["power"]);
    for (to, size) in cases {
        let out = dir.join(format!("{to}-{size}.exr"));
        let o = relume(&["probe", "convert", s(src), "-o", s(&out), "--to", to, "--size", size]);
        assert!(o.status.success(), "{}", stderr(&o));
        let after = vec3(&info_json(&out, &["--mapping", to])["power"]);
        for c in 0..3 {
            assert!((after[c] - before[c]).abs() < tol * before[c], "{to} {size}: {after:?} vs {before:?}");
        }
    }
}

#[test]
fn convert_to_a_smaller_size_conserves_power() {
    let dir = scratch("power");
    let src = dir.join("sky.exr");
    let g = Geometry::new(Mapping::LatLong, 256, 128).unwrap();
    let img = HdrImage::from_fn(256, 128, |x, y| {
        let d = g.pixel_direction(x, y).unwrap();
        [0.2 + 3.0 * d.y().max(0.0).powi(8), 0.3 + (d.x() * 5.0).sin().abs(), (x % 7) as f32 * 0.1]
    });
    write(&src, &img);
    let cases = [
        ("latlong", "256"),
        ("latlong", "64"),
        ("cube-strip", "32"),
        ("mirrorball", "128"),
        ("angular", "128"),
        ("cube-cross-v", "16"),
    ];
    assert_power_kept(&src, &dir, &cases, 0.005);
    // The real sun: a few texels carrying most of the energy.
    let Some(venice) = relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr") else {
        return;
    };
    let cases = [
        ("latlong", "1024"),
        ("latlong", "256"),
        ("cube-strip", "256"),
        ("cube-cross-h", "64"),
        ("mirrorball", "512"),
        ("mirrorball", "128"),
        ("angular", "256"),
    ];
    assert_power_kept(&venice, &dir, &cases, 0.005);
}

#[test]
fn yaw_and_conventions_rotate_the_probe() {
    let dir = scratch("yaw");
    let src = dir.join("one.exr");
    let g = Geometry::new(Mapping::LatLong, 64, 32).unwrap();
    let (x, y) = g.pixel_of(Direction::Z);
    let mut img = HdrImage::filled(64, 32, [0.0; 3]);
    img.set(x, y, [1.0; 3]);
    write(&src, &img);
    let d = vec3(&info_json(&src, &["--yaw", "90"])["brightest_direction"]);
    assert!(d[0] > 0.99, "yaw 90 takes +Z to +X: {d:?}");
    let d = vec3(&info_json(&src, &["--convention", "blender"])["brightest_direction"]);
    assert!(d[0] > 0.99, "Blender's centre is +X: {d:?}");
    // Written back in the Blender convention, the bright texel sits in the image centre again.
    let out = dir.join("blender.exr");
    let o = relume(&[
        "probe",
        "convert",
        s(&src),
        "--convention",
        "blender",
        "-o",
        s(&out),
        "--to",
        "latlong",
        "--to-convention",
        "blender",
        "--size",
        "64",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let back = io::read_image(&out, &Default::default()).unwrap().image;
    let (bx, by) = (0..64 * 32)
        .map(|i| (i % 64, i / 64))
        .max_by(|a, b| back.get(a.0, a.1)[0].total_cmp(&back.get(b.0, b.1)[0]))
        .unwrap();
    assert!(
        (bx as i64 - x as i64).abs() <= 1 && (by as i64 - y as i64).abs() <= 1,
        "({bx},{by}) vs ({x},{y})"
    );
    // It reads back as written, in Blender's convention: its light is still at +X. Read in
    // OpenEXR's, its centre was +Z, in silence.
    let back = info_json(&out, &[]);
    let d = vec3(&back["brightest_direction"]);
    assert!(d[0] > 0.99, "read back, the light stays at +X: {d:?}");
    assert_eq!(back["convention"], "blender");
    let text = String::from_utf8(relume(&["probe", "info", s(&out)]).stdout).unwrap();
    assert!(text.contains("mapping:     latlong (blender convention)"), "{text}");
    assert_eq!(info_json(&src, &[])["convention"], "openexr");
    let o = relume(&["probe", "info", s(&out), "--convention", "openexr", "--json"]);
    let d = vec3(&serde_json::from_slice::<Value>(&o.stdout).unwrap()["brightest_direction"]);
    assert!(d[2] > 0.99, "read as typed, in OpenEXR's: {d:?}");
    assert!(stderr(&o).contains("though relume wrote it in the blender convention"), "{}", stderr(&o));
    // A .hdr records nothing, and says so.
    let hdr = dir.join("blender.hdr");
    let o = relume(&[
        "probe",
        "convert",
        s(&out),
        "-o",
        s(&hdr),
        "--to",
        "latlong",
        "--to-convention",
        "blender",
    ]);
    assert!(
        stderr(&o).contains(
            "records no convention, so relume reads it back in openexr's unless --convention blender"
        )
    );
}

#[test]
fn bad_pixels_fail_unless_sanitized() {
    let dir = scratch("nan");
    let path = dir.join("nan.pfm");
    let mut img = HdrImage::filled(16, 8, [1.0; 3]);
    img.set(3, 2, [f32::NAN, 1.0, 1.0]);
    img.set(5, 5, [f32::INFINITY, 1.0, 1.0]);
    img.set(6, 6, [-2.0, 1.0, 1.0]);
    // PFM keeps NaN and Inf as written.
    std::fs::write(&path, {
        let mut b = Vec::new();
        io::pfm::encode(&img, &mut b).unwrap();
        b
    })
    .unwrap();
    let out = dir.join("out.exr");
    let o = relume(&["probe", "convert", s(&path), "-o", s(&out), "--to", "latlong"]);
    // NaN and Inf are broken files; a negative pixel is light a codec rang below zero, kept.
    assert_fails(&o, "nan.pfm", "2 bad pixels (1 NaN, 1 Inf, 0 negative)");
    assert!(stderr(&o).contains("x=3, y=2"), "first position: {}", stderr(&o));
    assert!(!out.exists(), "no output after a failure");
    let o = relume(&["probe", "convert", s(&path), "-o", s(&out), "--to", "latlong", "--sanitize"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("set 3"), "{}", stderr(&o));
    let v = info_json(&path, &[]);
    assert_eq!((v["nan"].as_u64(), v["inf"].as_u64(), v["negative"].as_u64()), (Some(1), Some(1), Some(1)));
}

#[test]
fn malformed_files_are_clear_errors() {
    let dir = scratch("malformed");
    let good = dir.join("good.hdr");
    write(&good, &HdrImage::from_fn(64, 32, |x, y| [x as f32 * 0.1 + 0.05, y as f32, 1.0]));
    let bytes = std::fs::read(&good).unwrap();
    let truncated = dir.join("truncated.hdr");
    std::fs::write(&truncated, &bytes[..bytes.len() - 50]).unwrap();
    assert_fails(&relume(&["probe", "info", s(&truncated)]), "truncated.hdr", "truncated");
    let huge = dir.join("huge.hdr");
    std::fs::write(&huge, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2000000 +X 4000000\n\x02\x02").unwrap();
    assert_fails(&relume(&["probe", "info", s(&huge)]), "huge.hdr", "--max-pixels");
    let random = dir.join("random.exr");
    std::fs::write(&random, b"this is not an exr file at all").unwrap();
    assert_fails(&relume(&["probe", "info", s(&random)]), "random.exr", "unknown image format");
    let empty = dir.join("empty.hdr");
    std::fs::write(&empty, b"").unwrap();
    assert_fails(&relume(&["probe", "info", s(&empty)]), "empty.hdr", "empty");
    assert_fails(&relume(&["probe", "info", s(&dir)]), s(&dir), "directory");
    assert_fails(&relume(&["probe", "info", s(&dir.join("missing.exr"))]), "missing.exr", "No such file");
}

/// A probe piped in (`cat sky.hdr | relume probe info /dev/stdin`) is refused by name: its
/// header would be read and gone before its body, which then looked like no format at all.
#[cfg(unix)]
#[test]
fn a_piped_probe_is_refused_by_name() {
    use std::io::Write;
    let dir = scratch("piped");
    let src = dir.join("sky.pfm");
    write(&src, &HdrImage::filled(64, 32, [1.0; 3]));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_relume"))
        .args(["probe", "info", "/dev/stdin"])
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The run may refuse before it reads: a write that finds the pipe closed is no failure here.
    let _ = child.stdin.take().unwrap().write_all(&std::fs::read(&src).unwrap());
    let o = child.wait_with_output().unwrap();
    assert_fails(&o, "/dev/stdin", "is a pipe");
}

#[test]
fn shapes_that_do_not_fit_the_mapping_are_refused() {
    let dir = scratch("aspect");
    let square = dir.join("square.exr");
    write(&square, &HdrImage::filled(32, 32, [1.0; 3]));
    assert_fails(&relume(&["probe", "info", s(&square)]), "square.exr", "--mapping");
    assert!(relume(&["probe", "info", s(&square), "--mapping", "angular"]).status.success());
    assert_fails(&relume(&["probe", "info", s(&square), "--mapping", "latlong"]), "square.exr", "2:1");
    let odd = dir.join("odd.exr");
    write(&odd, &HdrImage::filled(30, 7, [1.0; 3]));
    assert_fails(&relume(&["probe", "info", s(&odd)]), "odd.exr", "cannot tell the mapping");
    let o = relume(&[
        "probe",
        "convert",
        s(&square),
        "--mapping",
        "mirrorball",
        "-o",
        s(&dir.join("x.exr")),
        "--to",
        "latlong",
        "--size",
        "30x20",
    ]);
    assert!(!o.status.success() && stderr(&o).contains("2:1"), "{}", stderr(&o));
}

#[test]
fn the_output_never_overwrites_the_input() {
    let dir = scratch("overwrite");
    let path = dir.join("probe.exr");
    write(&path, &HdrImage::filled(32, 16, [1.0; 3]));
    let before = std::fs::read(&path).unwrap();
    let sneaky = dir.join(".").join("probe.exr");
    let o = relume(&["probe", "convert", s(&path), "-o", s(&sneaky), "--to", "latlong"]);
    assert_fails(&o, "probe.exr", "overwrite");
    assert_eq!(std::fs::read(&path).unwrap(), before);
    // Read through a symlink, the input is its target: the output renamed over it would go.
    #[cfg(unix)]
    {
        let link = dir.join("link.exr");
        std::os::unix::fs::symlink(&path, &link).unwrap();
        let o = relume(&["probe", "convert", s(&link), "-o", s(&path), "--to", "latlong"]);
        assert_fails(&o, "probe.exr", "overwrite");
        assert_eq!(std::fs::read(&path).unwrap(), before);
    }
    // A folder named as the output is refused before any work, with its name.
    let folder = dir.join("folder.exr");
    std::fs::create_dir(&folder).unwrap();
    let o = relume(&["probe", "convert", s(&path), "-o", s(&folder), "--to", "latlong"]);
    assert_fails(&o, "folder.exr", "is a folder");
}

/// An output that is not a plain file is written into, never renamed over, which would
/// replace the node itself (as root, `--report /dev/stdout` replaced the /dev/stdout link with
/// a file):
/// a FIFO stays a FIFO and its reader gets the report; a link to stdout, which is what
/// `/dev/stdout` is, stays a link and stdout gets the report; a link to a file stays and its
/// target gets it. A socket is refused before any work.
#[cfg(target_os = "linux")]
#[test]
fn an_output_that_is_not_a_plain_file_is_written_into_and_stays() {
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("streams");
    let src = dir.join("sky.pfm");
    write(&src, &HdrImage::filled(64, 32, [1.0, 2.0, 3.0]));
    let prefilter = |map: &str, report: &Path| {
        let (map, report) = (dir.join(map), s(report).to_owned());
        std::process::Command::new(env!("CARGO_BIN_EXE_relume"))
            .args(["prefilter", s(&src), "--method", "sh", "-o", s(&map), "--report", &report])
            .output()
            .unwrap()
    };
    let is_report = |text: &str| serde_json::from_str::<Value>(text).is_ok_and(|v| v["method"] == "sh");
    let fifo = dir.join("fifo.json");
    let reader = relume_testkit::fifo::reader(&fifo);
    let o = prefilter("a.exr", &fifo);
    let read = String::from_utf8(reader.read()).unwrap();
    assert!(o.status.success() && is_report(&read), "{}: {read:?}", stderr(&o));
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    let to_stdout = dir.join("stdout.json");
    std::os::unix::fs::symlink("/proc/self/fd/1", &to_stdout).unwrap();
    let o = prefilter("b.exr", &to_stdout);
    assert!(o.status.success() && is_report(&String::from_utf8_lossy(&o.stdout)), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&to_stdout).unwrap().file_type().is_symlink());
    let (target, link) = (dir.join("target.json"), dir.join("link.json"));
    std::fs::write(&target, "old").unwrap();
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = prefilter("c.exr", &link);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(is_report(&std::fs::read_to_string(&target).unwrap()));
    let socket = dir.join("socket.json");
    let _listener = std::os::unix::net::UnixListener::bind(&socket).unwrap();
    assert_fails(&prefilter("d.exr", &socket), "socket.json", "is a socket");
    assert!(!dir.join("d.exr").exists());
}

#[test]
fn ball_crop_cuts_the_ball_out_of_a_photo() {
    let dir = scratch("crop");
    let (w, h) = (40, 30);
    // A 20×20 ball at (12, 5) inside a larger photo, bright at its centre (+Z).
    let mut photo = HdrImage::filled(w, h, [9.0; 3]);
    let g = Geometry::new(Mapping::MirrorBall, 20, 20).unwrap();
    for y in 0..20 {
        for x in 0..20 {
            let v = g.pixel_direction(x, y).map_or(0.0, |d| d.z().max(0.0));
            photo.set(12 + x, 5 + y, [v; 3]);
        }
    }
    let path = dir.join("photo.exr");
    write(&path, &photo);
    let v = info_json(&path, &["--mapping", "mirrorball", "--ball-crop", "12,5,20,20"]);
    let d = vec3(&v["brightest_direction"]);
    assert!(d[2] > 0.9, "{d:?}");
    assert_fails(
        &relume(&["probe", "info", s(&path), "--mapping", "mirrorball", "--ball-crop", "30,5,20,20"]),
        "photo.exr",
        "does not fit",
    );
}

#[test]
fn kerner_cube_converts_through_the_cli() {
    let Some(cube) = relume_testkit::shared("probes/openexr_kerner/KernerEnvCube.exr") else {
        return;
    };
    let Some(ll) = relume_testkit::shared("probes/openexr_kerner/KernerEnvLatLong.exr") else {
        return;
    };
    let dir = scratch("kerner");
    let out = dir.join("ll.exr");
    let o = relume(&["probe", "convert", s(&cube), "-o", s(&out), "--to", "latlong", "--size", "1024"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (vec3(&info_json(&out, &[])["power"]), vec3(&info_json(&ll, &[])["power"]));
    for c in 0..3 {
        assert!((a[c] - b[c]).abs() < 0.01 * b[c], "{a:?} vs {b:?}");
    }
}

#[test]
fn prefilter_of_a_constant_probe_writes_its_radiance() {
    let dir = scratch("prefilter-const");
    let src = dir.join("const.exr");
    write(&src, &HdrImage::filled(256, 128, [0.5, 1.0, 2.0]));
    for method in ["exact", "sh", "mc", "hybrid", "auto"] {
        let out = dir.join(format!("{method}.exr"));
        let report = dir.join(format!("{method}.json"));
        let o = relume(&[
            "prefilter",
            s(&src),
            "--method",
            method,
            "-o",
            s(&out),
            "--size",
            "32x16",
            "--report",
            s(&report),
        ]);
        assert!(o.status.success(), "{method}: {}", stderr(&o));
        let img = io::read_image(&out, &Default::default()).unwrap().image;
        assert_eq!((img.width(), img.height()), (32, 16));
        for p in img.pixels() {
            for (c, want) in [0.5, 1.0, 2.0].iter().enumerate() {
                // E/π of a constant probe is its radiance; 2e-4 covers the exact sum's horizon
                // clipping on this small probe.
                assert!((p[c] - want).abs() < 2e-4 * want, "{method}: {p:?}");
            }
        }
        let r = read_json(&report);
        if method == "auto" {
            expect_test::expect_file!["snapshots/prefilter_auto.json"].assert_eq(&run::redacted(&r, &dir));
        }
        assert!(
            r["estimated_error"]["rel_max"].as_f64().unwrap() < 1e-3,
            "{method}: {}",
            r["estimated_error"]
        );
    }
}

#[test]
fn estimate_off_skips_the_reference_and_the_report_says_there_is_no_estimate() {
    let dir = scratch("prefilter-no-estimate");
    let src = dir.join("const.exr");
    write(&src, &HdrImage::filled(256, 128, [0.5, 1.0, 2.0]));
    let report = dir.join("r.json");
    let o = relume(&["prefilter", s(&src), "--method", "sh", "--estimate", "off", "--report", s(&report)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("no error estimate"), "{}", stderr(&o));
    let r = read_json(&report);
    assert!(r["estimated_error"].is_null() && r["reference"].is_null(), "{r}");
    assert!(r["timings_ms"]["prefilter"].as_f64().is_some());
}

/// A pipe whose reading end is closed before the run starts: every write to it fails, as when
/// a reader such as `head` has gone, without depending on when it goes.
fn closed_pipe() -> std::io::PipeWriter {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    writer
}

/// A reader that has gone before the run prints (`relume probe info sky.exr | head -1` once
/// head has its line) ends the run quietly and with success, as for `cat` or `rg`: no panic.
#[test]
fn a_closed_stdout_ends_the_run_quietly() {
    let dir = scratch("closed-stdout");
    let src = dir.join("sky.pfm");
    write(&src, &HdrImage::filled(64, 32, [1.0, 2.0, 3.0]));
    let cases: [&[&str]; 3] = [
        &["probe", "info", s(&src)],
        &["probe", "info", s(&src), "--json"],
        &["prefilter", s(&src), "--method", "sh"],
    ];
    for args in cases {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_relume"))
            .args(args)
            .stdout(closed_pipe())
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        let err = stderr(&o);
        assert!(o.status.success() && !err.contains("panicked"), "{args:?}: {:?}, {err}", o.status);
    }
}

/// A stderr whose reader has gone (`2>&1 | head -1`, once head has its line) loses the
/// messages but not the work: the run writes its outputs and succeeds.
#[test]
fn a_closed_stderr_loses_the_messages_and_not_the_outputs() {
    let dir = scratch("closed-stderr");
    let src = dir.join("sky.pfm");
    // A negative pixel holding over 0.1% of the power: a warning before any output is written.
    let mut sky = HdrImage::filled(64, 32, [1.0; 3]);
    sky.set(3, 5, [-20.0; 3]);
    write(&src, &sky);
    let out = dir.join("irr.exr");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_relume"))
        .args(["prefilter", s(&src), "--method", "sh", "-o", s(&out)])
        .stderr(closed_pipe())
        .output()
        .unwrap();
    assert!(o.status.success(), "{:?}", o.status);
    assert!(out.is_file(), "no output written");
}

#[test]
fn prefilter_writes_ramamoorthi_hanrahan_sh_json() {
    let dir = scratch("prefilter-sh");
    let src = dir.join("const.exr");
    write(&src, &HdrImage::filled(64, 32, [1.0, 2.0, 3.0]));
    let json = dir.join("coeffs.json");
    let o = relume(&["prefilter", s(&src), "--method", "sh", "--order", "3", "--sh-json", s(&json)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v = read_json(&json);
    assert_eq!(v["order"], 3);
    assert_eq!(v["convention"], "ramamoorthi-hanrahan");
    let c = v["coefficients"].as_array().unwrap();
    assert_eq!(c.len(), 16);
    // L00 = L · Y00 · 4π = L · √(4π).
    let l00 = vec3(&c[0]);
    let root = (4.0 * std::f64::consts::PI).sqrt();
    for (got, want) in l00.iter().zip([1.0, 2.0, 3.0]) {
        assert!((got - want * root).abs() < 1e-3 * want * root, "{l00:?}");
    }
    assert!(vec3(&c[2]).iter().all(|v| v.abs() < 1e-3), "L10 of a constant is 0");
}

#[test]
fn prefilter_follows_the_probe_rotation() {
    let dir = scratch("prefilter-yaw");
    let src = dir.join("one.exr");
    let g = Geometry::new(Mapping::LatLong, 128, 64).unwrap();
    let (x, y) = g.pixel_of(Direction::Z);
    let mut img = HdrImage::filled(128, 64, [0.01; 3]);
    img.set(x, y, [1000.0; 3]);
    write(&src, &img);
    let out = dir.join("irr.exr");
    let o =
        relume(&["prefilter", s(&src), "--method", "exact", "--yaw", "90", "-o", s(&out), "--size", "64"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = vec3(&info_json(&out, &[])["brightest_direction"]);
    assert!(d[0] > 0.95, "the light moved from +Z to +X, and so did the irradiance: {d:?}");
}

#[test]
fn probe_info_reads_several_files_and_goes_on_past_one_it_cannot() {
    let dir = scratch("info-several");
    let (dim, bright) = (dir.join("dim.exr"), dir.join("bright.pfm"));
    write(&dim, &HdrImage::filled(64, 32, [0.25; 3]));
    write(&bright, &HdrImage::filled(32, 16, [4.0; 3]));
    let missing = dir.join("missing.hdr");
    let o = relume(&["probe", "info", s(&dim), s(&missing), s(&bright)]);
    // Each file that reads is reported, in order; the missing one is named, and fails the run.
    assert!(!o.status.success());
    let text = String::from_utf8(o.stdout.clone()).unwrap();
    let files: Vec<&str> = text.lines().filter(|l| l.starts_with("file:")).collect();
    assert_eq!(files, [format!("file:        {}", s(&dim)), format!("file:        {}", s(&bright))]);
    assert!(text.contains("mean:        2.500000e-1") && text.contains("mean:        4.000000e0"), "{text}");
    assert!(stderr(&o).contains("missing.hdr: No such file"), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 of 3 files could not be read"), "{}", stderr(&o));
    // JSON: an array, each entry the object one file alone gives, or its error.
    let o = relume(&["probe", "info", s(&dim), s(&missing), s(&bright), "--json"]);
    let all: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(all[0], info_json(&dim, &[]));
    assert_eq!(all[2], info_json(&bright, &[]));
    assert!(all[1]["error"].as_str().unwrap().contains("No such file"), "{}", all[1]);
    assert_eq!(all.as_array().unwrap().len(), 3);
}

#[test]
fn a_method_setting_typed_but_not_read_is_named() {
    let dir = scratch("unused-settings");
    let src = dir.join("p.exr");
    write(&src, &HdrImage::filled(64, 32, [1.0; 3]));
    let out = dir.join("irr.exr");
    let unused = |args: &[&str]| {
        let o = relume(&[&["prefilter", s(&src), "-o", s(&out), "--size", "16"], args].concat());
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        stderr(&o).lines().find(|l| l.contains("not used")).map(str::to_string)
    };
    let check = |args: &[&str], expect: Option<&str>| {
        let said = unused(args);
        assert_eq!(said.as_deref(), expect.map(|e| format!("relume: warning: {e}")).as_deref(), "{args:?}");
    };
    // --samples set nothing under auto, and --face nothing under sh, in silence.
    check(
        &["--samples", "1024"],
        Some(
            "--samples is not used: --method auto sets each candidate's own settings; name a --method to set them",
        ),
    );
    check(
        &["--method", "sh", "--samples", "64", "--face", "8"],
        Some("--samples and --face are not used by --method sh"),
    );
    check(
        &["--method", "hybrid", "--remainder", "exact", "--order", "4"],
        Some("--order is not used by --method hybrid"),
    );
    // What the method reads, a default typed out, and --order for --sh-json say nothing.
    check(&["--method", "mc", "--samples", "64", "--sampling", "mis", "--lookup", "filtered"], None);
    check(&["--method", "hybrid", "--order", "3", "--sources", "2", "--threshold", "10"], None);
    check(&["--method", "table", "--level", "1", "--face", "8"], None);
    check(&["--method", "exact", "--order", "4", "--sh-json", s(&dir.join("sh.json"))], None);
    check(&["--method", "sh", "--order", "2"], None);
}

#[test]
fn prefilter_refuses_absurd_parameters() {
    let dir = scratch("prefilter-bad");
    let src = dir.join("p.exr");
    write(&src, &HdrImage::filled(64, 32, [1.0; 3]));
    for (args, problem) in [
        // Each named by its flag, as clap parses it, with the range the library takes.
        (
            vec!["--method", "sh", "--order", "99"],
            "'--order <ORDER>': expected an SH order from 0 to 16, got 99",
        ),
        (
            vec!["--method", "mc", "--samples", "0"],
            "'--samples <SAMPLES>': expected a sample count from 1 to 1048576",
        ),
        (vec!["--method", "exact", "--level", "20"], "'--level <K>': expected a level from 0 to 12, got 20"),
        (
            vec!["--method", "table", "--face", "1"],
            "'--face <FACE>': expected texels a side from 2 to 1024, got 1",
        ),
        (vec!["--method", "auto", "--tolerance", "0"], "tolerance"),
        (vec!["--method", "auto", "--estimate", "off"], "--estimate off"),
    ] {
        let mut all = vec!["prefilter", s(&src)];
        all.extend(args);
        let o = relume(&all);
        assert!(!o.status.success() && stderr(&o).contains(problem), "{problem}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn prefilter_reads_a_cube_whose_face_the_coarse_levels_do_not_divide() {
    // Faces of 12 and 100 texels: not multiples of 16, where the ringing check read at level 4,
    // nor of 8, where auto's coarser candidates read.
    let dir = scratch("prefilter-cube");
    for face in [12, 100] {
        let g = Geometry::new(Mapping::CubeStrip, face, 6 * face).unwrap();
        let sky = HdrImage::from_fn(face, 6 * face, |x, y| {
            [1.0 + g.pixel_direction(x, y).unwrap().y().max(0.0); 3]
        });
        let src = dir.join(format!("cube{face}.exr"));
        let options = WriteOptions { mapping: Some(Mapping::CubeStrip), ..Default::default() };
        io::write_image(&src, &sky, &options).unwrap();
        for method in ["sh", "auto"] {
            let o = relume(&["prefilter", s(&src), "--method", method, "-o", s(&dir.join("irr.exr"))]);
            assert!(o.status.success(), "face {face}, {method}: {}", stderr(&o));
        }
    }
}

#[test]
fn prefilter_reports_ringing_and_auto_meets_the_tolerance_on_the_sun() {
    let Some(venice) = relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr") else { return };
    let dir = scratch("prefilter-venice");
    let sh = dir.join("sh.json");
    let o = relume(&["prefilter", s(&venice), "--method", "sh", "--order", "2", "--report", s(&sh)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&sh);
    let warnings: Vec<String> =
        r["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_owned()).collect();
    assert!(
        warnings.iter().any(|w| w.contains("rings") && w.contains("try --method hybrid")),
        "{warnings:?}"
    );
    // A hybrid that takes no source out rings as plain SH does, and is told to take them out.
    let hybrid = dir.join("hybrid.json");
    let o =
        relume(&["prefilter", s(&venice), "--method", "hybrid", "--sources", "0", "--report", s(&hybrid)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let warned = read_json(&hybrid)["warnings"].to_string();
    assert!(warned.contains("rings") && warned.contains("raise --sources"), "{warned}");
    assert!(!warned.contains("try --method hybrid"), "{warned}");
    let auto = dir.join("auto.json");
    let o = relume(&[
        "prefilter",
        s(&venice),
        "--tolerance",
        "1%",
        "--report",
        s(&auto),
        "-o",
        s(&dir.join("irr.exr")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&auto);
    assert!(r["estimated_error"]["rel_max"].as_f64().unwrap() <= 0.01, "{r}");
    assert!(r["tried"].as_array().unwrap().len() >= 2);
}

/// A glTF with one triangle in an external buffer; `mode` is the primitive mode, and
/// `offset` the accessor's byte offset into a 36-byte position view.
fn write_gltf(dir: &Path, name: &str, mode: u32, offset: usize) -> PathBuf {
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    for v in [0.0f32, 0.0, 1.0, 0.0, 0.0, 1.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
        "nodes": [{{"mesh": 0, "translation": [0, 0, 2]}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "mode": {mode}}}]}}],
        "buffers": [{{"uri": "{name}.bin", "byteLength": 60}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "accessors": [
          {{"bufferView": 0, "byteOffset": {offset}, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
          {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}]}}"#
    );
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn raster_writes_its_images_and_report() {
    let dir = scratch("raster");
    let obj = dir.join("quad.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = relume(&["raster", s(&obj), "--size", "16x8", "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["position.exr", "normal.exr", "coverage.png", "triangle_id.png", "overlap.png", "report.json"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let r = read_json(&out.join("report.json"));
    // A 16 × 8 texture over a unit quad: all 128 texels, from 4 vertices and 2 triangles.
    expect_test::expect_file!["snapshots/raster.json"].assert_eq(&run::redacted(&r, &dir));
    // OBJ's v = 0 is the bottom row: the bottom-left texel holds the point (0, 0, 0).
    let pos = io::read_image(&out.join("position.exr"), &Default::default()).unwrap().image;
    let p = pos.get(0, 7);
    assert!(p[0] < 0.1 && p[1] < 0.1, "{p:?}");
    // A glTF, with its node translation applied and UV (0, 0) at the top.
    let gltf = write_gltf(&dir, "tri", 4, 0);
    let out = dir.join("gltf");
    let o = relume(&["raster", s(&gltf), "--size", "8", "-o", s(&out), "--gutter", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let pos = io::read_image(&out.join("position.exr"), &Default::default()).unwrap().image;
    assert!((pos.get(0, 0)[2] - 2.0).abs() < 1e-5 && pos.get(0, 0)[0] < 0.2);
    // `--mesh`, as every other mesh command takes it, is the same run; not both at once.
    let flagged = dir.join("gltf-flag");
    let o = relume(&["raster", "--mesh", s(&gltf), "--size", "8", "-o", s(&flagged), "--gutter", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let same =
        |name: &str| std::fs::read(out.join(name)).unwrap() == std::fs::read(flagged.join(name)).unwrap();
    assert!(same("position.exr") && same("normal.exr"));
    let both = relume(&["raster", s(&gltf), "--mesh", s(&gltf), "--size", "8", "-o", s(&dir.join("both"))]);
    assert_fails(&both, "--mesh", "cannot be used with");
}

#[test]
fn raster_refuses_bad_meshes_clearly() {
    let dir = scratch("raster-bad");
    let cases = [
        (
            "range.obj",
            "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 9/3\n",
            "index 9 is out of range",
        ),
        ("nan.obj", "v 0 0 0\nv nan 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n", "not finite"),
        // Finite, but its edges' cross product overflows: the triangle would have no normal.
        (
            "far.obj",
            "v 0 0 0\nv 1e30 0 0\nv 0 1e30 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n",
            "beyond ±1e18",
        ),
        ("nofaces.obj", "v 0 0 0\nv 1 0 0\nvt 0 0\n", "no faces"),
        ("nouv.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n", "texture coordinates"),
    ];
    for (name, text, problem) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let out = dir.join(format!("{name}-out"));
        let o = relume(&["raster", s(&path), "--size", "8", "-o", s(&out)]);
        assert_fails(&o, name, problem);
        assert!(!out.join("report.json").exists());
    }
    let points = write_gltf(&dir, "points", 0, 0);
    assert_fails(
        &relume(&["raster", s(&points), "--size", "8", "-o", s(&dir.join("p"))]),
        "points.gltf",
        "not supported",
    );
    // Draco-compressed geometry, as many web exports carry it: named, not "invalid glTF".
    let required = r#""extensionsUsed": ["KHR_draco_mesh_compression"], "extensionsRequired": ["KHR_draco_mesh_compression"],"#;
    let plain = std::fs::read_to_string(write_gltf(&dir, "draco", 4, 0)).unwrap();
    let draco = dir.join("draco.gltf");
    std::fs::write(&draco, plain.replacen(r#""scene": 0,"#, &format!(r#"{required} "scene": 0,"#), 1))
        .unwrap();
    assert_fails(
        &relume(&["raster", s(&draco), "--size", "8", "-o", s(&dir.join("d"))]),
        "draco.gltf",
        "not supported: it requires KHR_draco_mesh_compression, which relume does not read",
    );
    let bad = write_gltf(&dir, "offset", 4, 4000);
    assert_fails(
        &relume(&["raster", s(&bad), "--size", "8", "-o", s(&dir.join("b"))]),
        "offset.gltf",
        "outside its buffer",
    );
    let glb = dir.join("junk.glb");
    std::fs::write(&glb, b"glTF\x02\x00\x00\x00garbage").unwrap();
    assert_fails(&relume(&["raster", s(&glb), "--size", "8", "-o", s(&dir.join("j"))]), "junk.glb", "glTF");
    assert_fails(
        &relume(&["raster", s(&dir.join("missing.obj")), "--size", "8", "-o", s(&dir.join("m"))]),
        "missing.obj",
        "No such file",
    );
}

#[test]
fn the_demo_runs_without_input_files() {
    let dir = scratch("demo");
    let o = relume(&["demo", "-o", s(&dir)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&dir.join("report.json"));
    // The demo knows its true albedo and exposure; the solver was told neither.
    let d = &r["delight"];
    let error = d["albedo_error_vs_truth"]["mean_rel"].as_f64().unwrap();
    // 1% sensor noise, auto's 1% irradiance tolerance, the mesh's own shadows in the capture,
    // solved with visibility, and the ball merged from five 8-bit shots (1.7% off the rendered
    // ball): measured 2.23% (1.19% from the rendered ball).
    assert!(error < 0.03, "albedo error {error}");
    // The paper's model leaves those shadows in the albedo: measured 7.8% mean, 70% p95.
    let paper = d["albedo_error_without_visibility"]["mean_rel"].as_f64().unwrap();
    assert!(paper > 3.0 * error, "without visibility {paper}, with {error}");
    let exposure = d["recovered_exposure"].as_f64().unwrap();
    assert!((exposure - 0.43).abs() < 0.01, "exposure {exposure}");
    let view = r["relight"]["view_error_vs_truth"]["mean_rel"].as_f64().unwrap();
    // Measured 2.49% with the merged ball.
    assert!(view < 0.03, "view error {view}");
    expect_test::expect_file!["snapshots/demo.json"].assert_eq(&run::redacted(&r, &dir));
    for f in ["panel.png", "albedo.exr", "albedo_truth.exr", "probe_a_mirrorball.exr", "relit_studio.exr"] {
        assert!(dir.join(f).exists(), "{f}");
    }
}

#[test]
fn cube_faces_round_trip_through_six_files() {
    let dir = scratch("faces");
    let src = dir.join("sky.exr");
    let g = Geometry::new(Mapping::LatLong, 128, 64).unwrap();
    write(
        &src,
        &HdrImage::from_fn(128, 64, |x, y| [1.0 + g.pixel_direction(x, y).unwrap().y().max(0.0), 0.5, 0.25]),
    );
    let pattern = dir.join("face_{face}.exr");
    let o = relume(&["probe", "convert", s(&src), "-o", s(&pattern), "--to", "cube-faces", "--size", "32"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in relume_probe::mapping::FACE_NAMES {
        let face = io::read_image(&dir.join(format!("face_{f}.exr")), &Default::default()).unwrap().image;
        assert_eq!((face.width(), face.height()), (32, 32));
    }
    // The +Y face looks up into the bright sky; read back, the six files hold the same power.
    let up = io::read_image(&dir.join("face_py.exr"), &Default::default()).unwrap().image;
    let down = io::read_image(&dir.join("face_ny.exr"), &Default::default()).unwrap().image;
    assert!(up.get(16, 16)[0] > 1.9 && (down.get(16, 16)[0] - 1.0).abs() < 1e-3);
    let (a, b) = (
        vec3(&info_json(&src, &[])["power"]),
        vec3(&info_json(&pattern, &["--mapping", "cube-faces"])["power"]),
    );
    assert!((a[0] - b[0]).abs() < 0.005 * a[0], "{a:?} vs {b:?}");
    // The pattern alone says what it is, as it did to the writer.
    let detected = info_json(&pattern, &[]);
    assert_eq!((detected["mapping"].as_str(), vec3(&detected["power"])), (Some("cube-faces"), b));
    let o = relume(&["probe", "convert", s(&src), "-o", s(&dir.join("nopattern.exr")), "--to", "cube-faces"]);
    assert_fails(&o, "nopattern.exr", "{face}");
}

/// The golden that `cargo xtask regress` measures every prefilter method against: E/π of Venice
/// at the 64 × 32 lat-long pixel centres, by the test kit's brute force over every pixel, which
/// shares no code with relume. `RELUME_BLESS=1` rewrites it; otherwise the file must be that sum.
#[test]
fn the_prefilter_golden_is_the_brute_force_sum() {
    let Some(venice) = relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr") else { return };
    let probe = io::read_image(&venice, &Default::default()).unwrap().image;
    let normals: Vec<[f32; 3]> = (0..64 * 32)
        .map(|i| relume_testkit::brute_force::latlong_direction(i % 64, i / 64, 64, 32))
        .collect();
    let sum = relume_testkit::brute_force::irradiance_over_pi(
        probe.pixels(),
        probe.width(),
        probe.height(),
        &normals,
    );
    let golden = HdrImage::new(64, 32, sum.iter().map(|e| e.map(|c| c as f32)).collect()).unwrap();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/golden/prefilter_venice_exact0_64x32.exr");
    if std::env::var("RELUME_BLESS").is_ok_and(|v| v == "1") {
        write(&path, &golden);
    }
    let stored = io::read_image(&path, &Default::default()).unwrap().image;
    relume_testkit::RelErrors::of(stored.pixels(), golden.pixels(), None).check(
        "the prefilter golden",
        // Both are f32; the file is float EXR, so it holds the sum to the bit.
        &[relume_testkit::Check::max(0.0, "a float EXR stores f32 exactly")],
    );
}
