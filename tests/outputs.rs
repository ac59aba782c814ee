//! Outputs and resources as a black box: every output planned before any work, written all or
//! nothing, Ctrl-C and stale temporary files, one writer at a time, memory known before it is
//! spent, arguments judged by their meaning, previews that look right, and the README's
//! walkthrough run as written.

#[path = "support/run.rs"]
mod run;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use relume_probe::HdrImage;
use relume_probe::io::{self, ReadOptions, WriteOptions};
use run::{assert_fails, read_json, relume, s, scratch, stderr};

/// A small scene: a UV sphere, a constant albedo and texture, and a constant sky.
struct Scene {
    dir: PathBuf,
    mesh: PathBuf,
    albedo: PathBuf,
    sky: PathBuf,
}

fn scene(name: &str, sky: [f32; 3]) -> Scene {
    let dir = scratch(name);
    let mesh = dir.join("sphere.obj");
    run::write_obj(&mesh, &relume_raster::Mesh { normals: Vec::new(), ..relume_raster::uv_sphere(24, 48) });
    let albedo = dir.join("albedo.exr");
    write(&albedo, &HdrImage::filled(64, 32, [0.5; 3]));
    let sky_path = dir.join("sky.pfm");
    write(&sky_path, &HdrImage::filled(64, 32, sky));
    Scene { dir, mesh, albedo, sky: sky_path }
}

fn write(path: &Path, image: &HdrImage) {
    io::write_image(path, image, &WriteOptions::default()).unwrap();
}

fn read(path: &Path) -> HdrImage {
    io::read_image(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")).image
}

/// The names in a folder, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| entries.flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    names.sort();
    names
}

/// `relume` as a child process, its stderr kept.
fn spawn(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_relume")).args(args).stderr(Stdio::piped()).spawn().unwrap()
}

/// Runs `relume` under a shell's address-space limit of `kb` kilobytes, so that a run that
/// allocates more fails instead of swapping the machine.
fn relume_within(kb: usize, args: &[&str]) -> Output {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    let line = format!("ulimit -v {kb}; exec '{}' {}", env!("CARGO_BIN_EXE_relume"), quoted.join(" "));
    Command::new("bash").args(["-c", &line]).output().unwrap()
}

#[test]
fn delight_s_glb_asset_opens_in_an_independent_reader_with_the_albedo_on_the_mesh() {
    let sc = scene("glb-asset", [1.0; 3]);
    let (out, png, glb) = (sc.dir.join("out.exr"), sc.dir.join("out.png"), sc.dir.join("asset.glb"));
    let delight = |asset: &Path| {
        relume(&[
            "delight",
            "--mesh",
            s(&sc.mesh),
            "--radiance",
            s(&sc.albedo),
            "--probe",
            s(&sc.sky),
            "-o",
            s(&out),
            "--png",
            s(&png),
            "--glb",
            s(asset),
            "--visibility",
            "off",
        ])
    };
    let o = delight(&glb);
    assert!(o.status.success(), "{}", stderr(&o));
    // The gltf crate validates what it reads (accessor bounds, indices, references).
    let bytes = std::fs::read(&glb).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap_or_else(|e| panic!("{e}"));
    let material = gltf.document.materials().next().unwrap();
    let pbr = material.pbr_metallic_roughness();
    assert_eq!((pbr.metallic_factor(), pbr.roughness_factor()), (0.0, 1.0), "a dielectric's diffuse albedo");
    let texture = pbr.base_color_texture().expect("a base-colour texture");
    assert!(matches!(
        texture.texture().source().source(),
        gltf::image::Source::View { mime_type: "image/png", .. }
    ));
    // The mesh relume solved on, and the albedo it wrote as its PNG.
    let options = relume_raster::LoadOptions::default();
    let (solved, asset) =
        (relume_raster::load(&sc.mesh, &options).unwrap(), relume_raster::load(&glb, &options).unwrap());
    assert_eq!(
        (asset.positions.len(), asset.triangles.len()),
        (solved.positions.len(), solved.triangles.len())
    );
    assert_eq!(
        (&asset.positions, &asset.uvs, &asset.triangles),
        (&solved.positions, &solved.uvs, &solved.triangles)
    );
    let colour = relume_raster::base_color(&glb, &options).unwrap().unwrap();
    let embedded =
        io::decode_image(&colour.image.unwrap().0, "asset", &ReadOptions::default()).unwrap().image;
    assert_eq!(embedded.pixels(), read(&png).pixels());
    let o = delight(&sc.dir.join("asset.gltf"));
    assert_fails(&o, "asset.gltf", "--glb writes binary glTF; name a .glb file");
}

#[test]
fn asset_gathers_each_texture_page_s_diffuse_map_into_one_glb() {
    let dir = scratch("asset-pages");
    let obj = dir.join("parts.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n\
         usemtl skin\nf 1/1 2/2 3/3\nusemtl glass\nf 2/2 4/4 3/3\n",
    )
    .unwrap();
    let colours = [("skin", [0.8, 0.2, 0.2]), ("glass", [0.1, 0.1, 0.9])];
    for (name, colour) in colours {
        write(&dir.join(format!("{name}.pfm")), &HdrImage::filled(8, 8, colour));
    }
    let glb = dir.join("parts.glb");
    let page = |name: &str| format!("{name}={}", s(&dir.join(format!("{name}.pfm"))));
    let (skin, glass) = (page("skin"), page("glass"));
    let o = relume(&["asset", "--mesh", s(&obj), "--page", &skin, "--page", &glass, "-o", s(&glb)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("2 pages of 2 triangles"), "{}", stderr(&o));
    // One primitive per page, each with its own material and image, as the gltf crate reads it.
    let gltf = gltf::Gltf::from_slice(&std::fs::read(&glb).unwrap()).unwrap_or_else(|e| panic!("{e}"));
    let blob = gltf.blob.clone().unwrap();
    let primitives: Vec<gltf::Primitive> = gltf.document.meshes().flat_map(|m| m.primitives()).collect();
    assert_eq!(primitives.len(), 2);
    for (prim, (name, colour)) in primitives.iter().zip(colours) {
        let options = relume_raster::LoadOptions { material: Some(name.into()), ..Default::default() };
        let page = relume_raster::load(&obj, &options).unwrap();
        let positions: Vec<[f32; 3]> = prim.reader(|_| Some(&blob)).read_positions().unwrap().collect();
        assert_eq!(positions, page.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>(), "{name}");
        // Each material is named as its page is, so that `--material` picks it again.
        assert_eq!(prim.material().name(), Some(name));
        let image = prim.material().pbr_metallic_roughness().base_color_texture().unwrap().texture().source();
        let gltf::image::Source::View { view, .. } = image.source() else { panic!("{name}: no view") };
        let png = &blob[view.offset()..view.offset() + view.length()];
        let texel = io::decode_image(png, name, &ReadOptions::default()).unwrap().image.get(3, 3);
        // 8-bit sRGB steps are under 0.5% of a linear value this bright.
        assert!((0..3).all(|c| (texel[c] - colour[c]).abs() < 0.01), "{name}: {texel:?} against {colour:?}");
    }
    let metal = format!("metal={}", s(&dir.join("skin.pfm")));
    let o = relume(&["asset", "--mesh", s(&obj), "--page", &metal, "-o", s(&dir.join("never.glb"))]);
    assert_fails(&o, "parts.obj", r#"no faces of a material named "metal" (found ["skin", "glass"])"#);
    assert!(!dir.join("never.glb").exists());
    let o = relume(&["asset", "--mesh", s(&obj), "--page", "skin", "-o", s(&dir.join("never.glb"))]);
    assert_fails(&o, "--page", "a page is PAGE=FILE");
}

#[test]
fn a_secondary_output_in_a_missing_folder_leaves_no_primary_output() {
    let sc = scene("missing-folder", [1.0; 3]);
    let (m, a, p) = (s(&sc.mesh), s(&sc.albedo), s(&sc.sky));
    let out = |name: &str| sc.dir.join(name).display().to_string();
    let missing = |name: &str| sc.dir.join("nodir").join(name).display().to_string();
    let before = listing(&sc.dir);
    // The command up to its last flag, and the output in the missing folder that flag names.
    let cases: [(Vec<String>, String); 5] = [
        (
            words(&["relight", "--mesh", m, "--albedo", a, "--probe", p, "-o", &out("relit.exr"), "--png"]),
            missing("relit.png"),
        ),
        (
            words(&[
                "delight",
                "--mesh",
                m,
                "--radiance",
                a,
                "--probe",
                p,
                "-o",
                &out("a.exr"),
                "--confidence",
            ]),
            missing("c.exr"),
        ),
        (
            words(&[
                "render",
                "--mesh",
                m,
                "--albedo",
                a,
                "--probe",
                p,
                "--size",
                "16",
                "-o",
                &out("v.png"),
                "--report",
            ]),
            missing("r.json"),
        ),
        (words(&["prefilter", p, "-o", &out("irradiance.exr"), "--sh-json"]), missing("sh.json")),
        // raster creates its own folder, not a missing parent.
        (words(&["raster", m, "--size", "16", "-o"]), missing("deeper")),
    ];
    for (mut args, path) in cases {
        args.push(path.clone());
        let o = relume(&strs(&args));
        // Every command names the folder; raster's own folder cannot be made in it.
        assert_fails(
            &o,
            &path,
            if args[0] == "raster" { "cannot create the folder" } else { "does not exist" },
        );
        let err = stderr(&o);
        assert!(!err.contains(".tmp-"), "the message names a temporary file: {err}");
        assert!(err.matches("os error").count() <= 1, "the OS error is repeated: {err}");
        assert_eq!(listing(&sc.dir), before, "relume {} left files", args.join(" "));
    }
}

#[test]
fn a_folder_output_that_is_a_file_is_named_so_and_left_alone() {
    let sc = scene("folder-file", [1.0; 3]);
    let taken = sc.dir.join("notes.txt");
    std::fs::write(&taken, "mine").unwrap();
    for args in [vec!["raster", s(&sc.mesh), "--size", "8", "-o", s(&taken)], vec!["demo", "-o", s(&taken)]] {
        let o = relume(&args);
        // It said "cannot create the folder: File exists (os error 17)".
        assert_fails(&o, "notes.txt", "is a file, not a folder for the outputs");
        assert_eq!(std::fs::read_to_string(&taken).unwrap(), "mine");
    }
    // A new folder named like an image is a file name given to a command that writes several.
    let image = sc.dir.join("normal.exr");
    let o = relume(&["raster", s(&sc.mesh), "--size", "8", "-o", s(&image)]);
    assert_fails(&o, "normal.exr", "the outputs are several files in a folder, and a .exr name is a file's");
    assert!(!image.exists());
}

fn words(args: &[&str]) -> Vec<String> {
    args.iter().map(|a| a.to_string()).collect()
}

#[test]
fn an_output_that_fails_while_written_takes_the_whole_set_with_it() {
    // The sky is brighter than a half float holds, so the EXR, written after the PNG, fails.
    let sc = scene("write-fails", [1e5; 3]);
    let before = listing(&sc.dir);
    let o = relume(&[
        "render",
        "--mesh",
        s(&sc.mesh),
        "--albedo",
        s(&sc.albedo),
        "--probe",
        s(&sc.sky),
        "--size",
        "16",
        "-o",
        s(&sc.dir.join("view.png")),
        "--exr",
        s(&sc.dir.join("view.exr")),
        "--pixel-type",
        "half",
    ]);
    assert_fails(&o, "view.exr", "half");
    assert_eq!(listing(&sc.dir), before);
}

#[test]
fn two_outputs_on_one_path_or_an_input_as_output_are_refused_before_work_starts() {
    let sc = scene("duplicates", [1.0; 3]);
    // A corrupt texture: a run that decoded before planning would blame it instead.
    let corrupt = sc.dir.join("corrupt.exr");
    std::fs::write(&corrupt, b"v/1\x01 not an EXR").unwrap();
    let (m, a, p, c) = (s(&sc.mesh), s(&sc.albedo), s(&sc.sky), s(&corrupt));
    let same = sc.dir.join("same.exr");
    let same_again = sc.dir.join(".").join("same.exr");
    let tga = sc.dir.join("view.tga");
    let cases: [(Vec<&str>, &str, &str); 4] = [
        (
            vec![
                "delight",
                "--mesh",
                m,
                "--radiance",
                c,
                "--probe",
                p,
                "-o",
                s(&same),
                "--confidence",
                s(&same_again),
            ],
            "same.exr",
            "two outputs of this run are the same file",
        ),
        (
            vec!["relight", "--mesh", m, "--albedo", c, "--probe", p, "-o", s(&same), "--report", s(&same)],
            "same.exr",
            "two outputs of this run are the same file",
        ),
        (
            vec!["relight", "--mesh", m, "--albedo", a, "--probe", p, "-o", a],
            "albedo.exr",
            "overwrite an input",
        ),
        (
            vec!["render", "--mesh", m, "--albedo", c, "--probe", p, "-o", s(&tga)],
            "view.tga",
            "unknown output format",
        ),
    ];
    for (args, file, problem) in cases {
        let o = relume(&args);
        assert_fails(&o, file, problem);
        assert!(!stderr(&o).contains("corrupt.exr"), "decoded before planning: {}", stderr(&o));
    }
    assert!(!same.exists());
}

/// A render that takes a while: ten turntable frames, a linear view and a report.
fn long_render(sc: &Scene, sky: &Path) -> Vec<String> {
    [
        "render",
        "--mesh",
        s(&sc.mesh),
        "--albedo",
        s(&sc.albedo),
        "--probe",
        s(sky),
        "--size",
        "256",
        "--spp",
        "16",
        "--turntable",
        "10",
        "-o",
        s(&sc.dir.join("view.png")),
        "--exr",
        s(&sc.dir.join("view.exr")),
        "--report",
        s(&sc.dir.join("view.json")),
    ]
    .into_iter()
    .map(String::from)
    .collect()
}

/// Waits until a file whose name starts with `prefix` appears in `dir`, or `child` ends.
fn wait_for(dir: &Path, prefix: &str, child: &mut std::process::Child) -> bool {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(120) {
        if listing(dir).iter().any(|n| n.starts_with(prefix)) {
            return true;
        }
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    false
}

#[test]
fn sigint_at_a_fifth_half_and_nine_tenths_of_a_render_leaves_nothing() {
    let sc = scene("sigint", [1.0; 3]);
    let before = listing(&sc.dir);
    let args = long_render(&sc, &sc.sky);
    let args = strs(&args);
    // Frame k's temporary file appears once k of the ten frames are rendered.
    for (share, frame) in [("20%", 2), ("50%", 5), ("90%", 9)] {
        let mut child = spawn(&args);
        let started = wait_for(&sc.dir, &format!(".view_{frame:03}.png.tmp-"), &mut child);
        assert!(started, "{share}: the run ended before frame {frame}: {:?}", child.wait_with_output());
        let interrupt = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
        assert!(interrupt.success());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130), "{share}: {}", stderr(&o));
        assert_eq!(listing(&sc.dir), before, "{share}: left behind");
    }
}

#[test]
fn temporary_files_of_dead_processes_are_removed_and_live_ones_kept() {
    let sc = scene("stale", [1.0; 3]);
    // A process that has ended: its id names no running process.
    let mut gone = Command::new("true").spawn().unwrap();
    let dead = gone.id();
    gone.wait().unwrap();
    let stale = sc.dir.join(format!(".relit.exr.tmp-{dead}-0"));
    let live = sc.dir.join(format!(".relit.exr.tmp-{}-0", std::process::id()));
    let stale_lock = sc.dir.join(".relit.exr.lock");
    for f in [&stale, &live] {
        std::fs::write(f, vec![7u8; 4096]).unwrap();
    }
    // A lock file a killed run left: nobody holds its lock, so it blocks nothing.
    std::fs::write(&stale_lock, dead.to_string()).unwrap();
    let relit = sc.dir.join("relit.exr");
    let o = relume(&[
        "relight",
        "--mesh",
        s(&sc.mesh),
        "--albedo",
        s(&sc.albedo),
        "--probe",
        s(&sc.sky),
        "-o",
        s(&relit),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stale.exists(), "the dead process's temporary file stayed");
    assert!(live.exists(), "a live process's temporary file was removed");
    assert!(relit.exists() && !stale_lock.exists());
}

/// A name the file system takes is written, up to its 255 bytes: the temporary and lock
/// files beside it carry the name's first 200 bytes (cut at a character), which once made
/// theirs too long. A stale temporary file of such a name is still found and removed.
#[test]
fn an_output_named_near_the_file_name_limit_is_written() {
    let dir = scratch("long-names");
    let src = dir.join("sky.pfm");
    write(&src, &HdrImage::filled(16, 8, [1.0; 3]));
    let mut gone = Command::new("true").spawn().unwrap();
    let dead = gone.id();
    gone.wait().unwrap();
    // 250 and 246 bytes with the extension; two bytes a character in the second.
    for name in [format!("{}.exr", "a".repeat(246)), format!("{}.exr", "é".repeat(121))] {
        let stem: String = name
            .chars()
            .scan(0, |n, c| {
                *n += c.len_utf8();
                (*n <= 200).then_some(c)
            })
            .collect();
        let stale = dir.join(format!(".{stem}.tmp-{dead}-0"));
        std::fs::write(&stale, b"left by a killed run").unwrap();
        let out = dir.join(&name);
        let o = relume(&["probe", "convert", s(&src), "--to", "latlong", "-o", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(read(&out).width(), 16);
        assert!(!stale.exists(), "the dead process's temporary file stayed");
    }
}

/// The mean of an image's pixels, green channel.
fn mean_green(path: &Path) -> f64 {
    let image = read(path);
    image.pixels().iter().map(|p| p[1] as f64).sum::<f64>() / image.pixels().len() as f64
}

#[test]
fn a_second_run_on_the_same_outputs_refuses_naming_the_first_and_the_set_stays_whole() {
    let sc = scene("concurrent", [1.0; 3]);
    let bright = sc.dir.join("bright.pfm");
    write(&bright, &HdrImage::filled(64, 32, [4.0; 3]));
    let mut first = spawn(&strs(&long_render(&sc, &sc.sky)));
    assert!(wait_for(&sc.dir, ".view_000.png.tmp-", &mut first), "the first run did not start writing");
    let second = relume(&strs(&long_render(&sc, &bright)));
    assert_fails(&second, "view", &format!("another relume (process {})", first.id()));
    let o = first.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // Every file is the first run's: its report names its probe, and its view is its sky.
    assert!(read_json(&sc.dir.join("view.json"))["probe"].as_str().unwrap().ends_with("sky.pfm"));
    let sky_view = mean_green(&sc.dir.join("view.exr"));

    // Two runs started together, on different skies, again and again: each set is one run's.
    for round in 0..3 {
        let runs = [&sc.sky, &bright].map(|sky| spawn(&strs(&long_render(&sc, sky))));
        for child in runs {
            let o = child.wait_with_output().unwrap();
            let err = stderr(&o);
            assert!(o.status.success() || err.contains("another relume (process"), "round {round}: {err}");
        }
        let report = read_json(&sc.dir.join("view.json"));
        let from_bright = report["probe"].as_str().unwrap().ends_with("bright.pfm");
        let view = mean_green(&sc.dir.join("view.exr"));
        // The bright sky is four times the other: the view follows the report's probe.
        let expect = if from_bright { 4.0 * sky_view } else { sky_view };
        assert!((view / expect - 1.0).abs() < 0.01, "round {round}: a mixed set ({view} against {expect})");
    }
}

fn strs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

/// A sparse file that stands for an 800 MB uncompressed EXR: a real header, no pixels.
fn huge_exr(dir: &Path) -> PathBuf {
    let layout = relume_testkit::files::exr_layout(12000, 11112);
    let path = dir.join("huge.exr");
    std::fs::write(&path, &layout.header).unwrap();
    std::fs::OpenOptions::new().write(true).open(&path).unwrap().set_len(layout.total).unwrap();
    assert!(layout.total > 800_000_000);
    path
}

/// 50 MB of address space: less than the EXR's file, let alone its pixels.
const SMALL: usize = 50 * 1024;

#[test]
fn an_800_mb_exr_is_refused_from_its_header_within_50_mb() {
    let dir = scratch("huge-exr");
    let huge = huge_exr(&dir);
    let h = s(&huge);
    let cases: [(Vec<&str>, &str); 3] = [
        (vec!["probe", "info", h, "--max-pixels", "1000000"], "more than the limit of 1000000 pixels"),
        (vec!["prefilter", h, "--mapping", "latlong", "--max-memory", "1G"], "more than --max-memory 1.0 GB"),
        (
            vec!["probe", "convert", h, "--to", "latlong", "-o", "out.exr", "--max-memory", "2G"],
            "needs about 4.5 GB of memory",
        ),
    ];
    for (args, problem) in cases {
        assert_fails(&relume_within(SMALL, &args), "huge.exr", problem);
    }
}

#[test]
fn a_16384_raster_is_refused_under_max_memory_before_it_allocates() {
    let sc = scene("raster-memory", [1.0; 3]);
    let out = sc.dir.join("raster");
    // 16384² texels at 58 bytes each is 14.5 GiB; the refusal says so and what would fit.
    let o = relume_within(
        SMALL,
        &["raster", s(&sc.mesh), "--size", "16384", "--max-memory", "2G", "-o", s(&out)],
    );
    assert_fails(&o, "16384x16384", "needs about 14.5 GB of memory, more than --max-memory 2.0 GB");
    assert!(stderr(&o).contains("--size would fit (4096 or less)"), "{}", stderr(&o));
    assert!(!out.exists(), "the raster's folder was created");
}

/// A glTF of one triangle whose base colour is `image`, a file beside it.
fn textured_gltf(dir: &Path, image: &str) -> PathBuf {
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "material": 0}}]}}],
        "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
        "textures": [{{"source": 0}}], "images": [{{"uri": "{image}"}}],
        "buffers": [{{"uri": "tri.bin", "byteLength": 60}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "accessors": [
          {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
          {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}]}}"#
    );
    let path = dir.join("tri.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn a_gltf_s_own_texture_is_counted_before_it_is_decoded() {
    let sc = scene("gltf-memory", [1.0; 3]);
    // 4096² texels: 200 MB decoded, 4 GB to relight with shadows; a few kB as a flat PNG.
    let png = WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..Default::default() };
    io::write_image(&sc.dir.join("big.png"), &HdrImage::filled(4096, 4096, [0.5; 3]), &png).unwrap();
    let gltf = textured_gltf(&sc.dir, "big.png");
    let (g, p, out) = (s(&gltf), s(&sc.sky), sc.dir.join("out.exr"));
    let view = sc.dir.join("view.png");
    // The glTF's texture used to count as no pixels: each run went on to decode it, and past
    // 50 MB of address space, failed without a word of why.
    let cases: [(Vec<&str>, &str); 4] = [
        (vec!["relight", "--mesh", g, "--probe", p, "-o", s(&out)], "relighting "),
        (vec!["render", "--mesh", g, "--probe", p, "-o", s(&view)], "rendering "),
        (vec!["delight", "--mesh", g, "--radiance", g, "--probe", p, "-o", s(&out)], "delighting "),
        (
            vec!["render", "--mesh", g, "--albedo", g, "--visibility", "off", "--probe", p, "-o", s(&view)],
            "rendering ",
        ),
    ];
    for (args, doing) in &cases {
        let o = relume_within(SMALL, &[&args[..], &["--max-memory", "40M"]].concat());
        assert_fails(&o, "tri.gltf", "more than --max-memory 40 MB");
        assert!(stderr(&o).contains(doing), "{}", stderr(&o));
    }
    let relight = relume_within(SMALL, &[&cases[0].0[..], &["--max-memory", "40M"]].concat());
    assert!(stderr(&relight).contains("relighting ") && stderr(&relight).contains("tri.gltf (4096x4096)"));
    // Its header, not its decoding, says it is over --max-pixels.
    let o = relume_within(SMALL, &[&cases[0].0[..], &["--max-pixels", "1000000"]].concat());
    assert_fails(
        &o,
        "tri.gltf (its base-colour texture)",
        "4096x4096 is more than the limit of 1000000 pixels",
    );
}

#[test]
fn memory_advice_once_followed_fits() {
    let sc = scene("memory-advice", [1.0; 3]);
    let albedo = sc.dir.join("albedo_1k.exr");
    write(&albedo, &HdrImage::filled(1024, 1024, [0.5; 3]));
    let (m, a, p) = (s(&sc.mesh), s(&albedo), s(&sc.sky));
    let view = sc.dir.join("view.png");
    let render = |extra: &[&str]| {
        let base = ["render", "--mesh", m, "--albedo", a, "--probe", p, "-o", s(&view), "--spp", "1"];
        relume(&[&base[..], extra].concat())
    };
    // At 2048 the advice named 2048 itself: it left out the albedo's shadows (263 MB), which
    // do not shrink with the film.
    let o = render(&["--size", "2048", "--max-memory", "350M"]);
    assert_fails(&o, "sphere.obj", "more than --max-memory 350 MB; a --size of ");
    let advised = stderr(&o).split("a --size of ").nth(1).unwrap().split(' ').next().unwrap().to_string();
    assert!(advised.parse::<u32>().unwrap() < 2048, "{}", stderr(&o));
    let o = render(&["--size", &advised, "--max-memory", "350M"]);
    assert!(o.status.success(), "the advised --size {advised}: {}", stderr(&o));
    // Where no film fits beside the shadows, it says what does.
    let o = render(&["--max-memory", "200M"]);
    assert_fails(
        &o,
        "sphere.obj",
        "the albedo's shadows and light take about 263 MB of it: --visibility off",
    );
    assert!(render(&["--max-memory", "200M", "--visibility", "off"]).status.success());
    // Where nothing of use fits, it says so; "a texture of 0x0 or less would fit" said nothing.
    let out = sc.dir.join("albedo_out.exr");
    let o = relume(&[
        "delight",
        "--mesh",
        m,
        "--radiance",
        a,
        "--probe",
        p,
        "-o",
        s(&out),
        "--max-memory",
        "13M",
    ]);
    assert_fails(
        &o,
        "albedo_1k.exr (1024x1024)",
        "not even a side of 64 fits beside what it reads and keeps",
    );
}

/// An OBJ of an `n` × `n` grid of quads over the unit square, two triangles each, its heights
/// a ramp of period 5, written as exporters write one: six decimals, a `vt` per vertex.
fn bumpy_grid_obj(n: usize, path: &Path) {
    use std::fmt::Write;
    let mut text = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let h = ((i * 7 + j * 3) % 5) as f64 * 0.2 / n as f64;
            writeln!(text, "v {:.6} {h:.6} {:.6}", i as f64 / n as f64, j as f64 / n as f64).unwrap();
        }
    }
    for j in 0..=n {
        for i in 0..=n {
            writeln!(text, "vt {:.6} {:.6}", i as f64 / n as f64, j as f64 / n as f64).unwrap();
        }
    }
    let k = |i: usize, j: usize| j * (n + 1) + i + 1;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (k(i, j), k(i + 1, j), k(i + 1, j + 1), k(i, j + 1));
            writeln!(text, "f {a}/{a} {c}/{c} {b}/{b}\nf {a}/{a} {d}/{d} {c}/{c}").unwrap();
        }
    }
    std::fs::write(path, text).unwrap();
}

/// A mesh's cost is its triangles', counted before it is read: the 21 MB OBJ of 320,000
/// triangles at 64² texels is all mesh (measured: 69 MB estimated, 71 MB peak). Costed as
/// four times its file, it was 1.35 times the peak; and it was 0.4 of delight's peak with
/// the occluders of its shadows left out.
#[test]
fn the_estimate_of_a_large_mesh_is_within_a_quarter_of_the_measured_peak() {
    let dir = scratch("mesh-memory");
    let obj = dir.join("grid.obj");
    bumpy_grid_obj(400, &obj);
    let out = dir.join("raster");
    let o = relume(&["raster", s(&obj), "--size", "64", "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = out.join("report.json");
    assert_eq!(read_json(&report)["triangles"], 320_000);
    let (estimate, peak) = estimate_and_peak(&report);
    assert!((estimate / peak - 1.0).abs() < 0.25, "estimated {estimate}, measured {peak}");
}

/// A report's estimated memory and the peak measured, in bytes.
fn estimate_and_peak(report: &Path) -> (f64, f64) {
    let memory = &read_json(report)["memory"];
    (memory["estimated_bytes"].as_f64().unwrap(), memory["peak_bytes"].as_f64().unwrap())
}

#[test]
fn the_delight_memory_estimate_is_within_a_quarter_of_the_measured_peak() {
    let sc = scene("delight-memory", [1.0; 3]);
    let texture = sc.dir.join("capture.exr");
    write(&texture, &HdrImage::filled(2048, 2048, [0.3; 3]));
    let report = sc.dir.join("report.json");
    let o = relume(&[
        "delight",
        "--mesh",
        s(&sc.mesh),
        "--radiance",
        s(&texture),
        "--probe",
        s(&sc.sky),
        "-o",
        s(&sc.dir.join("albedo_out.exr")),
        "--report",
        s(&report),
        // The estimate counts every texel as traced: a convex sphere traces none.
        "--visibility",
        "off",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (estimate, peak) = estimate_and_peak(&report);
    // The issue's bound; the kernel's high-water mark (VmHWM) is the measurement.
    assert!((estimate / peak - 1.0).abs() < 0.25, "estimated {estimate}, measured {peak}");
}

#[test]
fn the_estimate_of_pages_solved_at_once_is_within_a_quarter_of_the_measured_peak() {
    let sc = scene("delight-pages-memory", [1.0; 3]);
    // Two quads, a page each, solved in one atlas of both.
    let obj = sc.dir.join("pages.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 3 1 0\nv 2 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         usemtl a\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\nusemtl b\nf 5/1 6/2 7/3\nf 5/1 7/3 8/4\n",
    )
    .unwrap();
    let pages: Vec<String> = ["a", "b"]
        .iter()
        .map(|name| {
            let path = sc.dir.join(format!("{name}.exr"));
            write(&path, &HdrImage::filled(1024, 1024, [0.3; 3]));
            format!("{name}={}", s(&path))
        })
        .collect();
    let report = sc.dir.join("report.json");
    let o = relume(&[
        "delight",
        "--mesh",
        s(&obj),
        "--page",
        &pages[0],
        "--page",
        &pages[1],
        "--probe",
        s(&sc.sky),
        "-o",
        s(&sc.dir.join("albedo_out.exr")),
        "--report",
        s(&report),
        "--visibility",
        "off",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (estimate, peak) = estimate_and_peak(&report);
    // The bound of one page's estimate. Measured 0.99 when written; 1.27 when the pages' own
    // textures were counted as held through the solve, which holds only their atlas.
    assert!((estimate / peak - 1.0).abs() < 0.25, "estimated {estimate}, measured {peak}");
}

#[test]
fn arguments_are_blamed_on_the_argument_and_judged_by_their_meaning() {
    let sc = scene("arguments", [1.0; 3]);
    let (m, a, p) = (s(&sc.mesh), s(&sc.albedo), s(&sc.sky));
    let o = sc.dir.join("out.exr");
    let delight = |extra: &[&str]| {
        let mut args = vec!["delight", "--mesh", m, "--radiance", a, "--probe", p, "-o", s(&o)];
        args.extend_from_slice(extra);
        relume(&args)
    };
    let cases: [(&[&str], &str, &str); 9] = [
        (
            &["--reference-albedo", "1.5", "--reference-mask", a],
            "--reference-albedo",
            "an albedo must be in (0, 1]",
        ),
        (&["--texture-exposure", "200"], "--texture-exposure", "expected -100 to 100"),
        (&["--scale", "-2"], "--scale", "must be positive, got -2"),
        (&["--probe-scale", "-2"], "--probe-scale", "must be positive, got -2"),
        (&["--tolerance", "-0.1"], "--tolerance", "must be positive, got -0.1"),
        (&["--tolerance", "2"], "--tolerance", "an error of 200%; give a fraction or a percentage"),
        (&["--irradiance-floor", "-1"], "--irradiance-floor", "must be a fraction in [0, 1) or a percentage"),
        // Finite as typed, but not in f32: the probe went to inf and NaN, the map to 0.
        (&["--probe-scale", "1e40"], "--probe-scale", "outside single precision's range"),
        (&["--scale", "1e31"], "--scale", "a gain of 2^103; expected 2^-100 to 2^100"),
    ];
    for (extra, flag, meaning) in cases {
        let run = delight(extra);
        assert_fails(&run, flag, meaning);
        assert!(!stderr(&run).contains("albedo.exr:"), "blamed on a file: {}", stderr(&run));
    }
    assert!(delight(&["--texture-exposure", "-2"]).status.success(), "a negative exposure is meaningful");
    // A scale in range that still takes a bright probe past f32.
    let bright = scene("arguments-bright", [1e10; 3]);
    let args =
        ["--mesh", s(&bright.mesh), "--radiance", a, "--probe", s(&bright.sky), "--probe-scale", "1e30"];
    let run = relume(&[&["delight"], &args[..], &["-o", s(&o)]].concat());
    assert_fails(&run, "sky.pfm", "--probe-scale 1e30 takes its brightest pixels past");
    let fov = relume(&["render", "--mesh", m, "--albedo", a, "--probe", p, "--fov", "0", "-o", s(&o)]);
    assert_fails(&fov, "--fov", "a field of view must be in (0, 180) degrees");
}

#[test]
fn output_flags_that_shape_no_output_are_named() {
    let sc = scene("unused-output-flags", [1.0; 3]);
    let (m, a, p) = (s(&sc.mesh), s(&sc.albedo), s(&sc.sky));
    let out = |name: &str| sc.dir.join(name).display().to_string();
    let (irr_exr, irr_hdr, irr_png, relit, view, probe) =
        (out("irr.exr"), out("irr.hdr"), out("irr.png"), out("relit.exr"), out("view.png"), out("c.png"));
    let preview = "it shapes PNG previews only, and this run writes";
    let check = |args: &[&str], expect: &[&str]| {
        let o = relume(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let said: Vec<String> = (stderr(&o).lines())
            .filter(|l| l.contains("not used"))
            .map(|l| l.trim_start_matches("relume: warning: ").to_string())
            .collect();
        assert_eq!(said, expect, "{args:?}");
    };
    // Each of these changed nothing, in silence: an EXR is linear, a PNG or .hdr has no sample type.
    check(
        &["prefilter", p, "-o", &irr_exr, "--exposure", "3"],
        &[&format!("--exposure is not used: {preview} {irr_exr}")],
    );
    check(
        &["prefilter", p, "-o", &irr_hdr, "--pixel-type", "half", "--tonemap", "reinhard", "--exposure", "1"],
        &[
            &format!(
                "--exposure and --tonemap are not used: they shape PNG previews only, and this run writes {irr_hdr}"
            ),
            &format!("--pixel-type is not used: it sets an EXR's samples, and this run writes {irr_hdr}"),
        ],
    );
    check(
        &["probe", "convert", p, "--to", "latlong", "-o", &probe, "--pixel-type", "half"],
        &[&format!("--pixel-type is not used: it sets an EXR's samples, and this run writes {probe}")],
    );
    check(
        &[
            "relight",
            "--mesh",
            m,
            "--albedo",
            a,
            "--probe",
            p,
            "-o",
            &relit,
            "--tonemap",
            "clamp",
            "--visibility",
            "off",
        ],
        &[&format!("--tonemap is not used: {preview} {relit}")],
    );
    check(
        &[
            "render",
            "--mesh",
            m,
            "--albedo",
            a,
            "--probe",
            p,
            "-o",
            &view,
            "--size",
            "16",
            "--pixel-type",
            "half",
        ],
        &[&format!("--pixel-type is not used: it sets an EXR's samples, and this run writes {view}")],
    );
    // Where an output takes them, and where nothing was typed, nothing is said.
    check(&["prefilter", p, "-o", &irr_png, "--exposure", "3", "--tonemap", "clamp"], &[]);
    check(&["prefilter", p, "-o", &irr_exr, "--pixel-type", "half"], &[]);
    check(&["prefilter", p, "-o", &irr_hdr], &[]);
    check(
        &["prefilter", p, "--size", "64"],
        &["--size is not used: it sizes the irradiance map, and no -o names one"],
    );
    let png = out("relit.png");
    let relit_png = ["relight", "--mesh", m, "--albedo", a, "--probe", p, "-o", &relit, "--png", &png];
    check(
        &[&relit_png[..], &["--exposure", "1", "--pixel-type", "half", "--visibility", "off"]].concat(),
        &[],
    );
}

/// sRGB bytes of a PNG.
fn png_bytes(path: &Path) -> image::RgbImage {
    image::open(path).unwrap().to_rgb8()
}

#[test]
fn render_auto_exposure_shows_a_white_object_under_the_studio_unclipped() {
    // A white object in a bright room: radiance 6 everywhere, the object's included.
    let sc = scene("auto-exposure", [6.0; 3]);
    let white = sc.dir.join("white.exr");
    write(&white, &HdrImage::filled(64, 32, [1.0; 3]));
    let (view, report) = (sc.dir.join("view.png"), sc.dir.join("view.json"));
    let args =
        ["render", "--mesh", s(&sc.mesh), "--albedo", s(&white), "--probe", s(&sc.sky), "--size", "48"];
    let o = relume(&[&args[..], &["-o", s(&view), "--report", s(&report)]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    // The log-average is 6, so auto puts it at 0.18: log2(0.18 / 6) stops.
    let ev = read_json(&report)["preview_exposure"].as_f64().unwrap();
    assert!((ev - (0.18f64 / 6.0).log2()).abs() < 0.02, "{ev}");
    let bytes = png_bytes(&view);
    let clipped = bytes.pixels().filter(|p| p.0.iter().any(|c| *c >= 250)).count();
    assert_eq!(clipped, 0, "{clipped} pixels blown out");
    // ACES of 0.18, sRGB-encoded: about 0.27 → 142; the default shows a mid tone.
    assert!(bytes.pixels().all(|p| (110..=170).contains(&p.0[1])), "{:?}", bytes.get_pixel(24, 24));
    // Given stops are kept.
    let fixed =
        relume(&[&args[..], &["-o", s(&view), "--report", s(&report), "--exposure", "-1.5"]].concat());
    assert!(fixed.status.success());
    assert_eq!(read_json(&report)["preview_exposure"].as_f64(), Some(-1.5));
}

#[test]
fn compare_panels_are_labelled_on_the_preview_and_a_texture_without_compare_is_refused() {
    // White under a sky of 1: the capture, the relit object and the background are all 1.
    let sc = scene("compare", [1.0; 3]);
    let white = sc.dir.join("white.exr");
    write(&white, &HdrImage::filled(64, 32, [1.0; 3]));
    let (view, exr) = (sc.dir.join("compare.png"), sc.dir.join("compare.exr"));
    let base = [
        "render",
        "--mesh",
        s(&sc.mesh),
        "--albedo",
        s(&white),
        "--texture",
        s(&white),
        "--probe",
        s(&sc.sky),
        // The faceted sphere's wedges below its face planes would shade the relit panel.
        "--visibility",
        "off",
    ];
    let refused = relume(&[&base[..], &["--size", "64", "-o", s(&view)]].concat());
    assert_fails(&refused, "--texture", "--compare");
    let o = relume(&[&base[..], &["--compare", "--size", "64", "-o", s(&view), "--exr", s(&exr)]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let (png, linear) = (png_bytes(&view), read(&exr));
    assert_eq!((png.width(), png.height()), (128, 64), "--size is each panel's");
    // A constant scene: every pixel is one grey but the labels' ink and outline, in the
    // top-left corner of each panel, 8 pixels high from row 4.
    let grey = png.get_pixel(32, 40).0;
    for panel in [0u32, 64] {
        let corner: Vec<[u8; 3]> = (4..12)
            .flat_map(|y| (panel + 4..panel + 40).map(move |x| (x, y)))
            .map(|(x, y)| png.get_pixel(x, y).0)
            .collect();
        assert!(corner.iter().any(|p| p[1] >= 250), "panel at {panel}: no white ink");
        assert!(corner.iter().any(|p| p[1] <= 5), "panel at {panel}: no outline");
    }
    let outside =
        (20..64).flat_map(|y| (0..128).map(move |x| (x, y))).filter(|&(x, y)| png.get_pixel(x, y).0 != grey);
    assert_eq!(outside.count(), 0, "pixels away from the labels differ");
    // The EXR is a measurement: no labels.
    let first = linear.pixels()[0];
    assert!(linear.pixels().iter().all(|p| (p[1] - first[1]).abs() < 1e-4), "labels in the EXR");
}

#[test]
fn the_default_camera_looks_at_the_front_of_an_obj_and_of_a_gltf() {
    // A sphere three times longer in Z than across: an OBJ is seen in profile, from +X.
    let sc = scene("front", [1.0; 3]);
    let mut long = relume_raster::uv_sphere(16, 32);
    for p in &mut long.positions {
        p.z *= 3.0;
    }
    let mesh = sc.dir.join("long.obj");
    run::write_obj(&mesh, &long);
    let report = sc.dir.join("view.json");
    let args = [
        "render",
        "--mesh",
        s(&mesh),
        "--albedo",
        s(&sc.albedo),
        "--probe",
        s(&sc.sky),
        "--size",
        "16",
        "--report",
        s(&report),
    ];
    let o = relume(&[&args[..], &["-o", s(&sc.dir.join("view.png"))]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    // It looks along -X, level but for the framing's 15° down.
    let forward = read_json(&report)["camera"]["forward"].clone();
    let f = |k: usize| forward[k].as_f64().unwrap();
    assert!(f(0) < -0.9 && f(2).abs() < 1e-3, "{forward}");
    // With Z up the same mesh stands upright, and the framing looks down along Z by 15°, not
    // along Y with the picture rolled onto its side.
    let o = relume(&[&args[..], &["-o", s(&sc.dir.join("z-up.png")), "--up", "0,0,1"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let forward = read_json(&report)["camera"]["forward"].clone();
    let f = |k: usize| forward[k].as_f64().unwrap();
    assert!(f(0) < -0.9 && f(1).abs() < 1e-3 && (f(2) + 15f64.to_radians().sin()).abs() < 1e-3, "{forward}");
    // The duck, a glTF, from +Z, glTF's front.
    let Some(duck) = relume_testkit::shared("meshes/duck/Duck.glb") else { return };
    let o = relume(&[
        "render",
        "--mesh",
        s(&duck),
        "--texture",
        s(&duck),
        "--probe",
        s(&sc.sky),
        "--size",
        "16",
        "--report",
        s(&report),
        "-o",
        s(&sc.dir.join("duck.png")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let forward = read_json(&report)["camera"]["forward"].clone();
    let f = |k: usize| forward[k].as_f64().unwrap();
    assert!(f(2) < -0.9 && f(0).abs() < 1e-3, "{forward}");
}

/// The direction of a lat-long image's brightest pixel.
fn brightest(image: &HdrImage) -> [f32; 3] {
    let (w, h) = (image.width(), image.height());
    let k = (0..w * h).max_by(|&a, &b| image.pixels()[a][1].total_cmp(&image.pixels()[b][1])).unwrap();
    relume_testkit::brute_force::latlong_direction(k % w, k / w, w, h)
}

/// The README's walkthrough: the first `sh` block after its heading.
fn walkthrough() -> String {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let section = readme.split("## A session on your own photos").nth(1).expect("the walkthrough's heading");
    let block = section.split("```sh\n").nth(1).expect("its code block");
    block.split("```").next().unwrap().to_string()
}

#[test]
fn the_readme_walkthrough_runs_as_written() {
    let dir = scratch("walkthrough");
    let bin = Path::new(env!("CARGO_BIN_EXE_relume")).parent().unwrap().to_path_buf();
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default());
    let script = walkthrough();
    assert!(script.lines().filter(|l| l.starts_with("relume ")).count() >= 5, "{script}");
    let o = Command::new("bash")
        .args(["-euo", "pipefail", "-c", &script])
        .current_dir(&dir)
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "the walkthrough failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        stderr(&o)
    );
    let session = dir.join("demo/session");
    for f in [
        "room.exr",
        "albedo.exr",
        "albedo.png",
        "confidence.exr",
        "delight.json",
        "relit.exr",
        "relit.png",
        "compare.png",
    ] {
        assert!(session.join(f).exists(), "{f} was not written");
    }
    // The sun of the probe cut from the photo is the demo's sun: the README's crop is right.
    let (room, sky) = (read(&session.join("room.exr")), read(&dir.join("demo/probe_a_sky.exr")));
    let angle = brightest(&room).iter().zip(brightest(&sky)).map(|(a, b)| a * b).sum::<f32>().acos();
    assert!(angle.to_degrees() < 1.5, "the sun is {:.2}° off", angle.to_degrees());
    // The albedo from the JPEG and the photographed ball is the demo's truth, within a few
    // percent: the README's --texture-exposure is the right one.
    let truth = read(&dir.join("demo/albedo_truth.exr"));
    let mean = |i: &HdrImage| i.pixels().iter().map(|p| p[1] as f64).sum::<f64>() / i.pixels().len() as f64;
    let found = read_json(&session.join("delight.json"))["albedo"]["mean"][1].as_f64().unwrap();
    assert!((found / mean(&truth) - 1.0).abs() < 0.05, "albedo mean {found} against {}", mean(&truth));
}
