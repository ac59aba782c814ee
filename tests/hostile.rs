//! Every subcommand against a corpus of hostile inputs, generated into `tests/bad-inputs/`.
//!
//! Each run must exit non-zero with a message naming the file, print no panic, leave no output
//! behind, leave its input byte-for-byte as it was, and finish in bounded time. Then: outputs are
//! bit-identical whatever the thread count and from run to run, and a killed run leaves no
//! output, only temporary files that the next run removes.

#[path = "support/run.rs"]
mod run;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use relume_probe::HdrImage;
use relume_probe::io::{self, WriteOptions};
use run::{relume, s, stderr};

/// What a hostile file is handed to.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Probe,
    Texture,
    /// A texture only delighting refuses: one too small to solve, which a relight may use.
    Radiance,
    Mesh,
    Mask,
}

/// The corpus folder, emptied and refilled.
fn corpus_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/bad-inputs");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn hdr_bytes(w: usize, h: usize) -> Vec<u8> {
    let mut bytes = Vec::new();
    relume_probe::io::hdr::encode(&HdrImage::filled(w, h, [0.5, 1.0, 2.0]), &mut bytes).unwrap();
    bytes
}

fn file_bytes(path: &Path, image: &HdrImage) -> Vec<u8> {
    io::write_image(path, image, &WriteOptions::default()).unwrap();
    std::fs::read(path).unwrap()
}

fn pfm(w: usize, h: usize, pixels: &[[f32; 3]]) -> Vec<u8> {
    relume_testkit::files::pfm(w, h, pixels)
}

/// A glb whose only buffer view points past the end of its buffer.
fn glb_with_bad_offsets() -> Vec<u8> {
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":36}],
        "bufferViews":[{"buffer":0,"byteOffset":4096,"byteLength":36}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"},
                     {"bufferView":0,"componentType":5126,"count":3,"type":"VEC2"}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1}}]}],
        "nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}"#;
    let mut json = json.as_bytes().to_vec();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let bin = vec![0u8; 36];
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}

/// Writes the corpus: (file name, role, what it must be rejected for).
/// A little-endian TIFF whose one IFD claims 100000 × 100000 RGB pixels and holds none.
fn huge_tiff_header() -> Vec<u8> {
    // (tag, type, value): width, height, bits, compression, photometric, strip offset,
    // samples, rows per strip, strip bytes; types 3 (short) and 4 (long).
    let entries: [(u16, u16, u32); 9] = [
        (256, 4, 100_000),
        (257, 4, 100_000),
        (258, 3, 8),
        (259, 3, 1),
        (262, 3, 2),
        (273, 4, 200),
        (277, 3, 3),
        (278, 4, 100_000),
        (279, 4, u32::MAX),
    ];
    let mut bytes = b"II*\0".to_vec();
    bytes.extend_from_slice(&8u32.to_le_bytes());
    bytes.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, kind, value) in entries {
        bytes.extend_from_slice(&tag.to_le_bytes());
        bytes.extend_from_slice(&kind.to_le_bytes());
        bytes.extend_from_slice(&1u32.to_le_bytes());
        bytes.extend_from_slice(&value.to_le_bytes());
    }
    bytes.extend_from_slice(&0u32.to_le_bytes());
    bytes.resize(bytes.len() + 100, 0);
    bytes
}

fn corpus(dir: &Path) -> Vec<(PathBuf, Role)> {
    let mut out = Vec::new();
    let mut add = |name: &str, role: Role, bytes: Vec<u8>| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        out.push((path, role));
    };
    // Radiance .hdr.
    let rle = hdr_bytes(64, 32);
    add("hdr_truncated_rle.hdr", Role::Probe, rle[..rle.len() * 3 / 5].to_vec());
    let flat = hdr_bytes(4, 2);
    add("hdr_truncated_flat.hdr", Role::Probe, flat[..flat.len() - 5].to_vec());
    add(
        "hdr_absurd_size.hdr",
        Role::Probe,
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 2000000000 +X 2000000000\n".to_vec(),
    );
    add(
        "hdr_negative_size.hdr",
        Role::Probe,
        b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y -5 +X 10\n".to_vec(),
    );
    add("hdr_bad_header.hdr", Role::Probe, b"#?RADIANCE\nFORMAT=garbage\nno blank line".to_vec());
    // EXR and PFM.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let random: Vec<u8> = (0..4096)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state as u8
        })
        .collect();
    add("random_bytes.exr", Role::Probe, random.clone());
    let mut magic_then_noise = vec![0x76, 0x2f, 0x31, 0x01];
    magic_then_noise.extend_from_slice(&random);
    add("exr_magic_then_noise.exr", Role::Probe, magic_then_noise);
    let exr = file_bytes(&dir.join("scratch_valid.exr"), &HdrImage::filled(64, 32, [1.0; 3]));
    add("exr_truncated_chunk_table.exr", Role::Probe, exr[..exr.len().min(400)].to_vec());
    add("pfm_bad_scale.pfm", Role::Probe, b"PF\n4 2\nabc\n".to_vec());
    // A header for 64 × 32 pixels and the data of 100.
    let mut short = b"PF\n64 32\n-1.0\n".to_vec();
    short.extend(std::iter::repeat_n(1.0f32.to_le_bytes(), 300).flatten());
    add("pfm_wrong_size.pfm", Role::Probe, short);
    add("pfm_zero_size.pfm", Role::Probe, b"PF\n0 0\n-1.0\n".to_vec());
    // PNG and empty files.
    let mut png = file_bytes(&dir.join("scratch_valid.png"), &HdrImage::filled(64, 32, [0.5; 3]));
    let idat = png.windows(4).position(|w| w == b"IDAT").unwrap();
    png[idat + 6] ^= 0xff;
    add("png_bad_crc.png", Role::Texture, png.clone());
    // A JPEG cut short: its decoder fills the missing rows with grey and says nothing.
    let jpeg = dir.join("scratch_valid.jpg");
    let texture = |x: u32, y: u32| image::Rgb([(x ^ y) as u8, (x * 7 + y * 3) as u8, (x * y) as u8]);
    image::RgbImage::from_fn(256, 128, texture).save(&jpeg).unwrap();
    let jpeg = std::fs::read(&jpeg).unwrap();
    // Cut in the scan, past the headers, where the decoder carries on.
    add("jpeg_truncated.jpg", Role::Texture, jpeg[..jpeg.len() * 4 / 5].to_vec());
    add("png_bad_crc_probe.png", Role::Probe, png);
    // TIFF: cut short, noise after the magic, and a header that claims 10^10 pixels.
    let mut tiff = std::io::Cursor::new(Vec::new());
    image::DynamicImage::from(image::RgbImage::from_fn(64, 32, texture))
        .write_to(&mut tiff, image::ImageFormat::Tiff)
        .unwrap();
    let tiff = tiff.into_inner();
    add("tiff_truncated.tif", Role::Texture, tiff[..tiff.len() / 2].to_vec());
    add("tiff_magic_then_noise.tif", Role::Probe, [&b"II*\0"[..], &random[..200]].concat());
    add("tiff_huge_header.tif", Role::Probe, huge_tiff_header());
    add("empty.hdr", Role::Probe, Vec::new());
    add("empty.exr", Role::Texture, Vec::new());
    add("empty.obj", Role::Mesh, Vec::new());
    // Meshes.
    let uvs = "vt 0 0\nvt 1 0\nvt 0 1\n";
    add(
        "obj_index_out_of_range.obj",
        Role::Mesh,
        format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{uvs}f 1/1 2/2 9/3\n").into_bytes(),
    );
    add(
        "obj_nan_vertex.obj",
        Role::Mesh,
        format!("v nan 0 0\nv 1 0 0\nv 0 1 0\n{uvs}f 1/1 2/2 3/3\n").into_bytes(),
    );
    add("obj_no_uvs.obj", Role::Mesh, b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec());
    add("obj_no_faces.obj", Role::Mesh, format!("v 0 0 0\nv 1 0 0\n{uvs}").into_bytes());
    let mut degenerate = format!("v 0 0 0\nv 1 0 0\nv 2 0 0\n{uvs}");
    degenerate.push_str(&"f 1/1 2/2 3/3\n".repeat(1_000_000));
    add("obj_million_degenerate.obj", Role::Mesh, degenerate.into_bytes());
    add("glb_bad_offsets.glb", Role::Mesh, glb_with_bad_offsets());
    // A header stating fewer bytes than it has: what `cargo fuzz run mesh` found.
    add("glb_short_header.glb", Role::Mesh, b"glTFmmm<\x03\0\0\0\0\0\0\0".to_vec());
    // Images with bad pixels or shapes.
    let mut nan = vec![[1.0f32; 3]; 64 * 32];
    nan[100] = [f32::NAN, 0.0, 0.0];
    add("probe_nan.pfm", Role::Probe, pfm(64, 32, &nan));
    let mut inf = vec![[1.0f32; 3]; 64 * 32];
    inf[7] = [f32::INFINITY; 3];
    add("probe_inf.pfm", Role::Probe, pfm(64, 32, &inf));
    add("texture_nan.pfm", Role::Texture, pfm(64, 32, &nan));
    // Negative light far past any codec's ringing (over 5% of the power): a broken file.
    let mut negative = vec![[1.0f32; 3]; 64 * 32];
    for p in negative.iter_mut().step_by(5) {
        *p = [-20.0, 1.0, 1.0];
    }
    add("probe_negative_broken.pfm", Role::Probe, pfm(64, 32, &negative));
    add("texture_1x1.pfm", Role::Radiance, pfm(1, 1, &[[0.5; 3]]));
    add("mask_wrong_size.pfm", Role::Mask, pfm(8, 8, &[[1.0; 3]; 64]));
    let folder = dir.join("a_directory.exr");
    std::fs::create_dir_all(&folder).unwrap();
    out.push((folder.clone(), Role::Probe));
    out.push((folder, Role::Texture));
    let _ = std::fs::remove_file(dir.join("scratch_valid.exr"));
    let _ = std::fs::remove_file(dir.join("scratch_valid.png"));
    let _ = std::fs::remove_file(dir.join("scratch_valid.jpg"));
    out
}

fn checksum(path: &Path) -> u64 {
    if path.is_dir() {
        return 0;
    }
    let bytes = std::fs::read(path).unwrap();
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x100_0000_01b3))
}

/// Good companions for the hostile file: a sphere, a sky, a texture the sphere fits.
fn good_inputs(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let mesh = relume_raster::Mesh { normals: Vec::new(), ..relume_raster::uv_sphere(8, 16) };
    let good = dir.join("good");
    std::fs::create_dir_all(&good).unwrap();
    let (m, p, t) = (good.join("sphere.obj"), good.join("sky.pfm"), good.join("texture.pfm"));
    run::write_obj(&m, &mesh);
    std::fs::write(&p, pfm(64, 32, &[[1.0; 3]; 64 * 32])).unwrap();
    std::fs::write(&t, pfm(64, 32, &[[0.5; 3]; 64 * 32])).unwrap();
    // The other photo of a two-photo bracket.
    image::RgbImage::from_fn(64, 32, |x, _| image::Rgb([(x * 4) as u8; 3]))
        .save(good.join("photo.png"))
        .unwrap();
    (m, p, t)
}

#[test]
fn every_subcommand_refuses_every_hostile_input_cleanly() {
    let dir = corpus_dir();
    let (mesh, probe, texture) = good_inputs(&dir);
    // The outputs' folder exists, so that a run fails on its input and not on where it writes.
    let out_dir = dir.join("outputs");
    std::fs::create_dir_all(&out_dir).unwrap();
    let mut runs = 0;
    for (input, role) in corpus(&dir) {
        let before = checksum(&input);
        let name = input.file_name().unwrap().to_string_lossy().into_owned();
        let out = out_dir.join(format!("{name}.out.exr"));
        let (i, m, p, t, o) = (s(&input), s(&mesh), s(&probe), s(&texture), s(&out));
        let raster_out = out_dir.join(format!("{name}.raster"));
        let asset = out_dir.join(format!("{name}.out.glb"));
        let g = s(&asset);
        let photo = mesh.parent().unwrap().join("photo.png");
        let commands: Vec<Vec<&str>> = match role {
            Role::Probe => vec![
                vec!["probe", "info", i],
                vec!["probe", "convert", i, "--to", "latlong", "--size", "64", "-o", o],
                vec!["prefilter", i, "-o", o],
                vec!["delight", "--mesh", m, "--radiance", t, "--probe", i, "-o", o],
                vec!["relight", "--mesh", m, "--albedo", t, "--probe", i, "-o", o],
                vec!["render", "--mesh", m, "--albedo", t, "--probe", i, "--size", "16", "-o", o],
                vec!["probe", "find-ball", i],
                vec!["probe", "merge-balls", i, p, "--angle", "90", "--ball-crop", "auto", "-o", o],
            ],
            Role::Texture => vec![
                vec!["hdr", "merge", i, s(&photo), "--exposures", "1,4", "-o", o],
                vec!["delight", "--mesh", m, "--radiance", i, "--probe", p, "-o", o],
                vec!["relight", "--mesh", m, "--albedo", i, "--probe", p, "-o", o],
                vec!["render", "--mesh", m, "--albedo", i, "--probe", p, "--size", "16", "-o", o],
                vec!["render", "--mesh", m, "--texture", i, "--probe", p, "--size", "16", "-o", o],
                vec!["asset", "--mesh", m, "--albedo", i, "-o", g],
            ],
            Role::Radiance => vec![vec!["delight", "--mesh", m, "--radiance", i, "--probe", p, "-o", o]],
            Role::Mesh => vec![
                vec!["raster", i, "--size", "32", "-o", s(&raster_out)],
                vec!["delight", "--mesh", i, "--radiance", t, "--probe", p, "-o", o],
                vec!["relight", "--mesh", i, "--albedo", t, "--probe", p, "-o", o],
                vec!["render", "--mesh", i, "--albedo", t, "--probe", p, "--size", "16", "-o", o],
                vec!["asset", "--mesh", i, "--albedo", t, "-o", g],
            ],
            Role::Mask => vec![vec![
                "delight",
                "--mesh",
                m,
                "--radiance",
                t,
                "--probe",
                p,
                "--reference-albedo",
                "0.5",
                "--reference-mask",
                i,
                "-o",
                o,
            ]],
        };
        for args in commands {
            if args[..2] == ["probe", "info"] && name.starts_with("probe_") {
                // `probe info` is the report that counts bad pixels: it succeeds and says so.
                let run = relume(&[args.as_slice(), &["--json"]].concat());
                assert!(run.status.success(), "{}", stderr(&run));
                let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
                let counted =
                    v["nan"].as_u64().unwrap() + v["inf"].as_u64().unwrap() + v["negative"].as_u64().unwrap();
                assert!(counted > 0, "{v}");
                continue;
            }
            let start = Instant::now();
            let run = relume(&args);
            let took = start.elapsed();
            let err = stderr(&run);
            let what = format!("relume {}", args.join(" "));
            assert!(!run.status.success(), "{what} succeeded");
            assert!(!err.contains("panicked"), "{what} panicked: {err}");
            assert!(err.contains(&name), "{what}: the message does not name {name}: {err}");
            assert!(!out.exists() && !asset.exists(), "{what} left an output");
            assert!(!raster_out.join("report.json").exists(), "{what} wrote a raster report");
            assert_eq!(checksum(&input), before, "{what} changed its input");
            assert!(took < Duration::from_secs(20), "{what} took {took:?}");
            runs += 1;
        }
    }
    assert!(runs > 100, "{runs} runs");
    // No temporary file was left beside any output.
    if let Ok(entries) = std::fs::read_dir(&out_dir) {
        let left: Vec<_> = entries.flatten().map(|e| e.file_name()).collect();
        assert!(left.is_empty(), "left behind: {left:?}");
    }
}

/// Runs relume with `RAYON_NUM_THREADS` set.
fn relume_threads(args: &[&str], threads: &str) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_relume"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("run relume")
}

#[test]
fn outputs_are_bit_identical_whatever_the_thread_count_and_from_run_to_run() {
    let dir = run::scratch("threads");
    let (mesh, _, texture) = good_inputs(&dir);
    // A probe with a sun, so that auto, Monte Carlo and the hybrid all have work to do.
    let mut sky = vec![[0.8f32, 0.9, 1.0]; 64 * 32];
    sky[10 * 64 + 20] = [400.0; 3];
    let probe = dir.join("sun.pfm");
    std::fs::write(&probe, pfm(64, 32, &sky)).unwrap();
    let (m, p, t) = (s(&mesh), s(&probe), s(&texture));
    let cases: Vec<(&str, Vec<&str>)> = vec![
        ("mc.exr", vec!["prefilter", p, "--method", "mc", "--samples", "64", "--sampling", "mis"]),
        ("hybrid.exr", vec!["prefilter", p, "--method", "hybrid"]),
        ("delight.exr", vec!["delight", "--mesh", m, "--radiance", t, "--probe", p]),
        ("relight.exr", vec!["relight", "--mesh", m, "--albedo", t, "--probe", p]),
        (
            "render.exr",
            vec!["render", "--mesh", m, "--albedo", t, "--probe", p, "--size", "48", "--spp", "4", "-o"],
        ),
    ];
    for (name, args) in cases {
        let mut outputs = Vec::new();
        for (k, threads) in ["1", "2", "2"].iter().enumerate() {
            let out = dir.join(format!("{k}_{name}"));
            let mut a = args.clone();
            // render's -o is its PNG; the EXR is the linear view.
            let png = dir.join(format!("{k}_{name}.png"));
            if a[0] == "render" {
                a.extend([s(&png), "--exr", s(&out)]);
            } else {
                a.extend(["-o", s(&out)]);
            }
            let run = relume_threads(&a, threads);
            assert!(run.status.success(), "{}", stderr(&run));
            outputs.push(std::fs::read(&out).unwrap());
        }
        assert!(outputs[0] == outputs[1], "{name}: 1 and 2 threads differ");
        assert!(outputs[1] == outputs[2], "{name}: two runs differ");
    }
}

/// The names in a folder, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_killed_run_leaves_no_output_and_the_next_run_clears_what_it_left() {
    let dir = run::scratch("killed");
    let (mesh, probe, texture) = good_inputs(&dir);
    let (png, exr) = (dir.join("view.png"), dir.join("view.exr"));
    let args = ["render", "--mesh", s(&mesh), "--albedo", s(&texture), "--probe", s(&probe), "--size", "512"];
    let args = [&args[..], &["--spp", "16", "-o", s(&png), "--exr", s(&exr)]].concat();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_relume"))
        .args(&args)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // SIGKILL once the PNG is staged and before the EXR is: no handler runs. Planning makes
    // and removes a file of the same name to test the folder, before it takes the locks; only
    // a temporary file seen beside the lock is the staged PNG.
    let start = Instant::now();
    let staged = |names: &[String]| {
        names.iter().any(|n| n == ".view.png.lock") && names.iter().any(|n| n.starts_with(".view.png.tmp-"))
    };
    while !staged(&listing(&dir)) {
        assert!(child.try_wait().unwrap().is_none(), "the render ended before it staged its PNG");
        assert!(start.elapsed() < Duration::from_secs(60));
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let left = listing(&dir);
    assert!(!png.exists() && !exr.exists(), "a killed run left outputs: {left:?}");
    let pid = child.id();
    let temporary = format!(".view.png.tmp-{pid}-");
    assert!(left.iter().any(|n| n.starts_with(&temporary)), "{left:?}");
    // The next run on those outputs finds the dead run's files, removes them, and writes a
    // whole set.
    let o = relume(&args.iter().map(|a| &**a).collect::<Vec<_>>());
    assert!(o.status.success(), "{}", stderr(&o));
    let left = listing(&dir);
    assert!(left.iter().all(|n| !n.contains(&format!("tmp-{pid}")) && !n.ends_with(".lock")), "{left:?}");
    let image = relume_probe::io::read_image(&exr, &Default::default()).unwrap().image;
    assert_eq!((image.width(), image.height()), (512, 512));
}
