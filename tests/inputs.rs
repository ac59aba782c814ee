//! Real probes, meshes and textures as the tools people use write them: every shared probe with
//! no flags beyond its mapping, lossy EXRs' negative pixels, UVs outside [0, 1], mirrored glTF
//! nodes, concave OBJ polygons, cropped, multi-part and multi-layer EXRs, luminance-chroma,
//! rotated JPEGs, a glb's own texture and saturated colours. Each file is made here the way
//! its tool makes it (the exr crate's writer, image's JPEG encoder, glTF JSON by hand).

#[path = "support/run.rs"]
mod run;

use std::path::{Path, PathBuf};

use relume_probe::HdrImage;
use relume_probe::io::{self, ReadOptions, WriteOptions};
use run::{assert_fails, read_json, relume, s, scratch, stderr, write_obj};

fn read(path: &Path) -> HdrImage {
    io::read_image(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")).image
}

fn write(path: &Path, image: &HdrImage) {
    io::write_image(path, image, &WriteOptions::default()).unwrap();
}

fn info(path: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["probe", "info", s(path), "--json"];
    args.extend_from_slice(extra);
    let o = relume(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn power(v: &serde_json::Value) -> [f64; 3] {
    [0, 1, 2].map(|c| v["power"][c].as_f64().unwrap())
}

/// A small sphere and a constant texture it fits, for delight and relight runs.
fn sphere(dir: &Path) -> (PathBuf, PathBuf) {
    let mesh = dir.join("sphere.obj");
    write_obj(&mesh, &relume_raster::Mesh { normals: Vec::new(), ..relume_raster::uv_sphere(12, 24) });
    let texture = dir.join("texture.exr");
    write(&texture, &HdrImage::filled(64, 32, [0.3; 3]));
    (mesh, texture)
}

/// Every probe in the shared data, with the mapping flag its folder needs.
fn shared_probes() -> Option<Vec<(PathBuf, Vec<&'static str>)>> {
    let root = relume_testkit::shared("probes")?;
    let mut out = Vec::new();
    for folder in std::fs::read_dir(&root).unwrap().flatten() {
        for file in std::fs::read_dir(folder.path()).unwrap().flatten() {
            let path = file.path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let probe = name.ends_with(".hdr") || name.ends_with(".exr");
            if !probe || name.contains("_coverage") {
                continue;
            }
            let flags = if name.contains("mirrorball") { vec!["--mapping", "mirrorball"] } else { vec![] };
            out.push((path, flags));
        }
    }
    out.sort();
    Some(out)
}

#[test]
fn every_shared_probe_runs_through_prefilter_delight_and_relight_with_no_flags_beyond_the_mapping() {
    let Some(probes) = shared_probes() else { return };
    assert!(probes.len() >= 18, "{} probes", probes.len());
    let dir = scratch("every-probe");
    let (mesh, texture) = sphere(&dir);
    for (k, (probe, flags)) in probes.iter().enumerate() {
        let out = |name: &str| dir.join(format!("{k}_{name}"));
        let (irr, albedo, relit) = (out("irr.exr"), out("albedo.exr"), out("relit.exr"));
        let runs: [Vec<&str>; 3] = [
            vec!["prefilter", s(probe), "--size", "32x16", "-o", s(&irr)],
            vec![
                "delight",
                "--mesh",
                s(&mesh),
                "--radiance",
                s(&texture),
                "--probe",
                s(probe),
                "-o",
                s(&albedo),
            ],
            vec![
                "relight",
                "--mesh",
                s(&mesh),
                "--albedo",
                s(&texture),
                "--probe",
                s(probe),
                "-o",
                s(&relit),
            ],
        ];
        for mut args in runs {
            args.extend_from_slice(flags);
            let o = relume(&args);
            assert!(o.status.success(), "relume {}: {}", args.join(" "), stderr(&o));
        }
    }
}

#[test]
fn blender_sunset_keeps_its_sun_raw_and_sanitized() {
    let Some(sunset) = relume_testkit::shared("probes/blender_studiolights/sunset.exr") else { return };
    let dir = scratch("sunset");
    // No flags: the 4 negative pixels stay in every integral; auto's map against a brute-force
    // sum over the file's own raw pixels, which shares no code with relume.
    let irr = dir.join("irr.exr");
    let o = relume(&["prefilter", s(&sunset), "--size", "64x32", "-o", s(&irr)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let probe = read(&sunset);
    let normals: Vec<[f32; 3]> = (0..64 * 32)
        .map(|i| relume_testkit::brute_force::latlong_direction(i % 64, i / 64, 64, 32))
        .collect();
    let truth = relume_testkit::brute_force::irradiance_over_pi(probe.pixels(), 1024, 512, &normals);
    // In luminance, the metric of docs/methods.md.
    let lum = |p: &[f32; 3]| [(0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64) as f32; 3];
    let truth: Vec<[f32; 3]> = truth.iter().map(|e| lum(&e.map(|c| c as f32))).collect();
    let ours: Vec<[f32; 3]> = read(&irr).pixels().iter().map(lum).collect();
    let errors = relume_testkit::RelErrors::of(&ours, &truth, None);
    let rms = errors.rms();
    eprintln!("sunset: auto against the brute force, rel RMS {rms:.5}, max {:.5}", errors.max());
    // The issue's bar; zeroing the sun's pixel instead gave 2.5% RMS and 6.4% max.
    assert!(rms < 0.002, "{rms}");
    // --sanitize zeroes the sun's one negative channel, not the sun: its red power stays.
    let (raw, sanitized) = (power(&info(&sunset, &[])), power(&info(&sunset, &["--sanitize"])));
    assert!((sanitized[0] - raw[0]).abs() < 1e-4 * raw[0], "{sanitized:?} vs {raw:?}");
    let v = info(&sunset, &[]);
    assert_eq!(v["negative"], 4, "{v}");
    assert!(v["most_negative"].as_f64().unwrap() < 0.0);
}

/// A 64 × 32 sky with `count` negative pixels of `value` in its top rows.
fn sky_with_negatives(count: usize, value: f32) -> HdrImage {
    let mut sky = HdrImage::filled(64, 32, [1.0; 3]);
    for i in 0..count {
        sky.pixels_mut()[i * 7] = [value, 1.0, 1.0];
    }
    sky
}

#[test]
fn negative_pixels_are_kept_warned_or_refused_by_their_share_of_the_power() {
    let dir = scratch("negatives");
    let (mesh, texture) = sphere(&dir);
    let (albedo, report) = (dir.join("albedo.exr"), dir.join("report.json"));
    let delight = |probe: &Path, extra: &[&str]| {
        let mut args = vec!["delight", "--mesh", s(&mesh), "--radiance", s(&texture), "--probe", s(probe)];
        args.extend_from_slice(&["-o", s(&albedo), "--report", s(&report)]);
        args.extend_from_slice(extra);
        relume(&args)
    };
    // Codec noise: 3 pixels of −0.001 on a sky of 1 are far under 0.1% of the power, kept quietly.
    let quiet = dir.join("quiet.pfm");
    std::fs::write(&quiet, relume_testkit::files::pfm(64, 32, sky_with_negatives(3, -0.001).pixels()))
        .unwrap();
    let o = delight(&quiet, &[]);
    assert!(o.status.success() && !stderr(&o).contains("negative pixels"), "{}", stderr(&o));
    let r = read_json(&dir.join("report.json"));
    assert_eq!(
        (r["probe_pixels"]["negative_pixels"].as_u64(), r["probe_pixels"]["negatives"].as_str()),
        (Some(3), Some("keep"))
    );
    // Ringing: −2 in 20 pixels is 0.2% of the red power near the top: kept, with a warning.
    let ringing = dir.join("ringing.pfm");
    std::fs::write(&ringing, relume_testkit::files::pfm(64, 32, sky_with_negatives(20, -2.0).pixels()))
        .unwrap();
    let o = delight(&ringing, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("negative pixels hold") && stderr(&o).contains("--negatives clamp"),
        "{}",
        stderr(&o)
    );
    // −50 in 200 pixels is no codec: refused, naming the flag.
    let broken = dir.join("broken.pfm");
    std::fs::write(&broken, relume_testkit::files::pfm(64, 32, sky_with_negatives(200, -50.0).pixels()))
        .unwrap();
    assert_fails(&delight(&broken, &[]), "broken.pfm", "--negatives clamp");
    // Converted to .hdr, whose RGBE cannot hold them, they are said to be written as 0.
    let rgbe = dir.join("ringing.hdr");
    let o = relume(&["probe", "convert", s(&ringing), "--to", "latlong", "-o", s(&rgbe)]);
    assert!(stderr(&o).contains("20 pixels with negative channels written as 0"), "{}", stderr(&o));
    let o = relume(&["probe", "convert", s(&ringing), "--to", "latlong", "-o", s(&dir.join("ringing.exr"))]);
    assert!(o.status.success() && !stderr(&o).contains("written as 0"), "{}", stderr(&o));
    assert!(!dir.join("albedo.exr").exists() || std::fs::remove_file(dir.join("albedo.exr")).is_ok());
    // The other policies: clamp counts the channels it set to 0; error refuses any.
    let o = delight(&broken, &["--negatives", "clamp"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&dir.join("report.json"))["probe_pixels"]["clamped_channels"], 200);
    assert_fails(&delight(&quiet, &["--negatives", "error"]), "quiet.pfm", "3 negative pixels");
    // NaN stays a broken file.
    let mut nan = sky_with_negatives(0, 0.0);
    nan.pixels_mut()[5] = [f32::NAN, 1.0, 1.0];
    let nan_path = dir.join("nan.pfm");
    std::fs::write(&nan_path, relume_testkit::files::pfm(64, 32, nan.pixels())).unwrap();
    assert_fails(&delight(&nan_path, &[]), "nan.pfm", "1 NaN");
}

#[test]
fn sanitize_works_per_channel() {
    let dir = scratch("sanitize");
    let mut sky = HdrImage::filled(64, 32, [1.0; 3]);
    sky.pixels_mut()[40] = [500.0, f32::NAN, -3.0];
    let path = dir.join("sky.pfm");
    std::fs::write(&path, relume_testkit::files::pfm(64, 32, sky.pixels())).unwrap();
    let out = dir.join("clean.pfm");
    let o = relume(&[
        "probe",
        "convert",
        s(&path),
        "--sanitize",
        "--to",
        "latlong",
        "--size",
        "64",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("set 2 NaN, Inf or negative channels"), "{}", stderr(&o));
    // The bright pixel keeps its red; only its NaN green and negative blue became 0.
    let v = info(&path, &["--sanitize"]);
    assert_eq!(
        (v["max"][0].as_f64(), v["min"][1].as_f64(), v["min"][2].as_f64()),
        (Some(500.0), Some(0.0), Some(0.0)),
        "{v}"
    );
}

/// `NAME.bin`: one triangle's three positions (0, 0, 0), (1, 0, 0), (0, 1, 0), then its three
/// UVs, as float32: the buffer the glTF tests' accessors 0 and 1 read.
fn write_triangle_bin(dir: &Path, name: &str) {
    let mut bin = Vec::new();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
}

/// A glTF of one triangle facing +Z, its node scaled by `scale`; no normals, so relume computes
/// them.
fn gltf_triangle(dir: &Path, name: &str, scale: [f32; 3]) -> PathBuf {
    write_triangle_bin(dir, name);
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
        "nodes": [{{"mesh": 0, "scale": [{}, {}, {}]}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}}}]}}],
        "buffers": [{{"uri": "{name}.bin", "byteLength": 60}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "accessors": [
          {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
          {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}]}}"#,
        scale[0], scale[1], scale[2]
    );
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn a_base_colour_texture_transform_moves_the_uvs_as_the_extension_defines() {
    let dir = scratch("texture-transform");
    let plain = gltf_triangle(&dir, "tri", [1.0; 3]);
    let json = std::fs::read_to_string(&plain).unwrap();
    // The triangle's UVs (0, 1), (1, 1), (0, 0): halved, turned a quarter counter-clockwise
    // about the origin and moved by (0.5, 0.5), uv' = (0.5, 0.5) + (½v, −½u), they are (1, 0.5),
    // (1, 0) and (0.5, 0.5): the top-right quadrant's half right of its diagonal.
    let transform = r#""extensions": {"KHR_texture_transform": {"offset": [0.5, 0.5], "rotation": 1.5707964, "scale": [0.5, 0.5]}}"#;
    let material = format!(
        r#""materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0, {transform}}}}}}}],
        "textures": [{{"source": 0}}], "images": [{{"uri": "red.png"}}], "extensionsUsed": ["KHR_texture_transform"],"#
    );
    let moved = json.replacen(r#""TEXCOORD_0": 1}}"#, r#""TEXCOORD_0": 1}, "material": 0}"#, 1).replacen(
        r#""buffers""#,
        &format!(r#"{material} "buffers""#),
        1,
    );
    let gltf = dir.join("moved.gltf");
    std::fs::write(&gltf, moved).unwrap();
    let coverage = |mesh: &Path, name: &str| {
        let out = dir.join(name);
        let o = relume(&["raster", s(mesh), "--size", "16", "--gutter", "0", "-o", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        (read(&out.join("coverage.png")), stderr(&o))
    };
    let (moved, said) = coverage(&gltf, "moved");
    let (stored, _) = coverage(&plain, "stored");
    let covered = |c: &HdrImage| -> Vec<(usize, usize)> {
        (0..16 * 16).map(|i| (i % 16, i / 16)).filter(|&(x, y)| c.get(x, y)[0] > 0.5).collect()
    };
    // As stored, half the square; moved, a quarter of that, where x ≥ 8, y < 8 and the texel
    // centres satisfy u + v ≥ 1.
    assert!(covered(&stored).len() > 100, "{}", covered(&stored).len());
    let quadrant = covered(&moved);
    assert!((20..=40).contains(&quadrant.len()), "{} texels: {quadrant:?}", quadrant.len());
    assert!(quadrant.iter().all(|&(x, y)| x >= 8 && y < 8 && x + y >= 15), "{quadrant:?}");
    assert!(said.contains("KHR_texture_transform is applied to the UVs of 1 primitive"), "{said}");
}

#[test]
fn a_mirrored_gltf_node_keeps_its_normals_facing_out() {
    let dir = scratch("mirrored");
    for (name, scale) in [("plain", [1.0, 1.0, 1.0]), ("mirrored", [-1.0, 1.0, 1.0])] {
        let out = dir.join(name);
        let mesh = gltf_triangle(&dir, name, scale);
        let o =
            relume(&["raster", s(&mesh), "--normals", "flat", "--size", "8", "--gutter", "0", "-o", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        let normals = read(&out.join("normal.exr"));
        // glTF: a transform with a negative determinant reverses the winding, so the face
        // still looks toward +Z.
        let covered: Vec<[f32; 3]> = normals.pixels().iter().copied().filter(|n| *n != [0.0; 3]).collect();
        assert!(!covered.is_empty() && covered.iter().all(|n| n[2] > 0.99), "{name}: {:?}", covered[0]);
    }
}

#[test]
fn uv_set_names_the_sets_a_mesh_has() {
    let dir = scratch("uv-set");
    let gltf = gltf_triangle(&dir, "two", [1.0; 3]);
    let bare = dir.join("bare.gltf");
    std::fs::write(&bare, std::fs::read_to_string(&gltf).unwrap().replace(r#", "TEXCOORD_0": 1"#, ""))
        .unwrap();
    let obj = dir.join("tri.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n").unwrap();
    let raster = |mesh: &Path, set: &str| {
        relume(&["raster", s(mesh), "--uv-set", set, "--size", "8", "-o", s(&dir.join(format!("out-{set}")))])
    };
    assert_fails(&raster(&gltf, "1"), "two.gltf", "a primitive has no TEXCOORD_1 (it has TEXCOORD_0)");
    assert_fails(&raster(&bare, "0"), "bare.gltf", "no TEXCOORD_0: no texture coordinates at all");
    // An OBJ has one set: asking for another used to rasterise set 0 in silence.
    assert_fails(&raster(&obj, "1"), "tri.obj", "UV set 1: an OBJ holds one set of texture coordinates");
    assert!(raster(&obj, "0").status.success() && raster(&gltf, "0").status.success());
}

/// `NAME.gltf`: the triangle with the material `material`'s JSON, and `grey.png` its image.
fn gltf_with_material(dir: &Path, name: &str, material: &str) -> PathBuf {
    let json = std::fs::read_to_string(gltf_triangle(dir, name, [1.0; 3])).unwrap();
    let materials = format!(
        r#""materials": [{material}], "textures": [{{"source": 0}}], "images": [{{"uri": "grey.png"}}], "buffers""#
    );
    let json = json.replacen(r#""TEXCOORD_0": 1}}"#, r#""TEXCOORD_0": 1}, "material": 0}"#, 1).replacen(
        r#""buffers""#,
        &materials,
        1,
    );
    let path = dir.join(format!("{name}.gltf"));
    std::fs::write(&path, json).unwrap();
    path
}

#[test]
fn a_gltf_base_colour_is_its_texture_times_its_factor() {
    let dir = scratch("gltf-factor");
    let options = WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..Default::default() };
    io::write_image(&dir.join("grey.png"), &HdrImage::filled(8, 8, [0.6; 3]), &options).unwrap();
    let texture = read(&dir.join("grey.png")).get(0, 0);
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    let tinted = gltf_with_material(
        &dir,
        "tinted",
        r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "baseColorFactor": [0.5, 1, 0.25, 0.7]}}"#,
    );
    // glTF 2.0 (3.9.2): the base colour is the texture's linear value times the factor, whose
    // alpha is coverage. Under a sky of radiance 1, E/π = 1, so that relit texels, and the
    // albedo solved from the glTF as its own capture, are that colour.
    let relit = dir.join("relit.exr");
    let o = relume(&["relight", "--mesh", s(&tinted), "--probe", s(&sky), "-o", s(&relit), "--gutter", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let albedo = dir.join("albedo.exr");
    let o = relume(&[
        "delight",
        "--mesh",
        s(&tinted),
        "--radiance",
        s(&tinted),
        "--probe",
        s(&sky),
        "-o",
        s(&albedo),
        "--visibility",
        "off",
        "--gutter",
        "0",
        "--clip-level",
        "off",
        "--pixel-type",
        "float",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let expect = [0.5 * texture[0], texture[1], 0.25 * texture[2]];
    for image in [read(&relit), read(&albedo)] {
        let covered: Vec<[f32; 3]> = image.pixels().iter().filter(|p| p[1] > 0.0).copied().collect();
        assert!(covered.len() > 10, "{} texels covered", covered.len());
        // 1.1%: auto's 1% tolerance on a constant sky, and half's steps.
        let off = |p: &[f32; 3]| (0..3).map(|c| (p[c] / expect[c] - 1.0).abs()).fold(0.0f32, f32::max);
        assert!(covered.iter().all(|p| off(p) < 0.011), "{:?} against {expect:?}", covered[0]);
    }
    // Vertex colours, which glTF multiplies in too, are named as not read.
    let coloured = dir.join("coloured.gltf");
    let json = std::fs::read_to_string(&tinted).unwrap();
    std::fs::write(&coloured, json.replace(r#""TEXCOORD_0": 1}"#, r#""TEXCOORD_0": 1, "COLOR_0": 0}"#))
        .unwrap();
    let coloured_run = relume(&["raster", s(&coloured), "--size", "8", "-o", s(&dir.join("coloured"))]);
    assert!(coloured_run.status.success(), "{}", stderr(&coloured_run));
    let said =
        "the COLOR_0 vertex colours of 1 primitive are not read: glTF multiplies them into the base colour";
    assert!(stderr(&coloured_run).contains(said), "{}", stderr(&coloured_run));
    // A sampler that clamps UVs past the border, where relume wraps them, is named.
    let mut bin = std::fs::read(dir.join("tinted.bin")).unwrap();
    bin[36..40].copy_from_slice(&(-0.5f32).to_le_bytes());
    std::fs::write(dir.join("clamped.bin"), &bin).unwrap();
    let clamped = dir.join("clamped.gltf");
    let json = json.replace("tinted.bin", "clamped.bin").replace(
        r#""textures": [{"source": 0}]"#,
        r#""textures": [{"source": 0, "sampler": 0}], "samplers": [{"wrapS": 33071}]"#,
    );
    std::fs::write(&clamped, json).unwrap();
    let o = relume(&["raster", s(&clamped), "--size", "8", "-o", s(&dir.join("clamped"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = "the base-colour sampler of 1 primitive clamps or mirrors UVs outside [0, 1], where relume wraps them";
    assert!(stderr(&o).contains(said), "{}", stderr(&o));
    assert!(!stderr(&coloured_run).contains("clamps or mirrors"), "{}", stderr(&coloured_run));
    // A factor alone has no texels to read, and is named; two factors on one image are refused,
    // as two images are.
    let flat = gltf_with_material(
        &dir,
        "flat",
        r#"{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 1, 0.25, 1]}}"#,
    );
    let o = relume(&["relight", "--mesh", s(&flat), "--probe", s(&sky), "-o", s(&relit)]);
    assert_fails(&o, "flat.gltf", "no base-colour texture, only a factor (0.5, 1, 0.25); give the texture");
    let json = std::fs::read_to_string(&tinted).unwrap();
    let second = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "baseColorFactor": [1, 0, 0, 1]}}], "textures""#;
    let two = json.replacen(
        r#""meshes": [{"primitives": [{"#,
        r#""meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 1}, {"#,
        1,
    );
    let two = two.replacen(r#"}], "textures""#, &format!("}}, {second}"), 1);
    let parts = dir.join("parts.gltf");
    std::fs::write(&parts, two).unwrap();
    let o = relume(&["relight", "--mesh", s(&parts), "--probe", s(&sky), "-o", s(&relit)]);
    assert_fails(
        &o,
        "parts.gltf",
        "tint their base colour by 2 factors ((1, 0, 0), (0.5, 1, 0.25)), and relume reads one",
    );
}

#[test]
fn a_gltf_texture_is_read_only_where_one_image_and_the_rasterised_uvs_map_it() {
    let dir = scratch("gltf-materials");
    write_triangle_bin(&dir, "parts");
    for (name, colour) in [("red", [0.8, 0.1, 0.1]), ("blue", [0.1, 0.1, 0.8])] {
        let options = WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..Default::default() };
        io::write_image(&dir.join(format!("{name}.png")), &HdrImage::filled(8, 8, colour), &options).unwrap();
    }
    // A body and a wheel, each with its own material and image; the wheel's maps by TEXCOORD_1.
    let primitive = |m: usize| {
        format!(
            r#"{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "material": {m}}}]}}"#
        )
    };
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 1]}}],
        "nodes": [{{"name": "Body", "mesh": 0}}, {{"name": "Wheel", "mesh": 1, "translation": [2, 0, 0]}}],
        "meshes": [{}, {}],
        "materials": [{{"name": "Paint", "pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}},
          {{"name": "Rubber", "pbrMetallicRoughness": {{"baseColorTexture": {{"index": 1, "texCoord": 1}}}}}}],
        "textures": [{{"source": 0}}, {{"source": 1}}],
        "images": [{{"uri": "red.png"}}, {{"uri": "blue.png"}}],
        "buffers": [{{"uri": "parts.bin", "byteLength": 60}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "accessors": [
          {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
          {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}]}}"#,
        primitive(0),
        primitive(1)
    );
    let gltf = dir.join("parts.gltf");
    std::fs::write(&gltf, json).unwrap();
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    let delight = |extra: &[&str]| {
        let out = dir.join("albedo.exr");
        let base = ["delight", "--mesh", s(&gltf), "--radiance", s(&gltf), "--probe", s(&sky), "-o", s(&out)];
        relume(&[&base[..], &["--visibility", "off", "--gutter", "0"], extra].concat())
    };
    // Two named materials with a texture each are two pages, solved at once: the wheel's, mapped
    // by another UV set, is refused.
    assert_fails(&delight(&[]), "parts.gltf", "mapped by TEXCOORD_1, but UV set 0");
    // Where a material has no name, no page can be picked by it: red texels through the
    // wheel's UVs, or blue through the body's, were read in silence.
    let unnamed = dir.join("unnamed.gltf");
    std::fs::write(&unnamed, std::fs::read_to_string(&gltf).unwrap().replace(r#""name": "Rubber", "#, ""))
        .unwrap();
    let o = relume(&[
        "delight",
        "--mesh",
        s(&unnamed),
        "--radiance",
        s(&unnamed),
        "--probe",
        s(&sky),
        "-o",
        s(&dir.join("never.exr")),
    ]);
    let both = "its primitives use 2 base-colour images (red.png, blue.png), and relume reads one texture";
    assert_fails(&o, "unnamed.gltf", &format!("{both} per mesh; --material NAME or --object NAME picks"));
    assert_fails(&delight(&["--object", "Wheel"]), "parts.gltf", "mapped by TEXCOORD_1, but UV set 0");
    let o = delight(&["--material", "Paint"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let by_material = read(&dir.join("albedo.exr"));
    let o = delight(&["--object", "Body"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let albedo = read(&dir.join("albedo.exr"));
    assert_eq!(albedo.pixels(), by_material.pixels(), "the body's material is the body");
    let missing = r#"no material named "Chrome" (found ["Paint", "Rubber"])"#;
    assert_fails(&delight(&["--material", "Chrome"]), "parts.gltf", missing);
    let none = r#"no triangles of the node or mesh named "Body" use the material named "Rubber""#;
    assert_fails(&delight(&["--object", "Body", "--material", "Rubber"]), "parts.gltf", none);
    let solved = albedo.pixels().iter().find(|p| **p != [0.0; 3]).copied().unwrap();
    assert!(solved[0] > 0.5 && solved[2] < 0.2, "the body's red: {solved:?}");
    // The same with the red image inside the file, as glTF-Embedded exports carry it.
    let red = base64::encode(std::fs::read(dir.join("red.png")).unwrap());
    let embedded = std::fs::read_to_string(&gltf)
        .unwrap()
        .replace(r#""uri": "red.png""#, &format!(r#""uri": "data:image/png;base64,{red}""#));
    std::fs::write(&gltf, embedded).unwrap();
    std::fs::remove_file(dir.join("red.png")).unwrap();
    let o = delight(&["--object", "Body"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&dir.join("albedo.exr")).pixels(), albedo.pixels());
    // The wheel without UVs: the body alone still solves, shaded by itself, and says why.
    let text = std::fs::read_to_string(&gltf).unwrap();
    let bare_wheel = text
        .replace(r#"{"POSITION": 0, "TEXCOORD_0": 1}, "material": 1"#, r#"{"POSITION": 0}, "material": 1"#);
    assert_ne!(bare_wheel, text);
    std::fs::write(&gltf, bare_wheel).unwrap();
    let o = delight(&["--object", "Body"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = relume(&[
        "delight",
        "--mesh",
        s(&gltf),
        "--radiance",
        s(&gltf),
        "--probe",
        s(&sky),
        "-o",
        s(&dir.join("albedo.exr")),
        "--object",
        "Body",
        "--visibility",
        "on",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let alone = r#"the faces --object "Body" picks are shaded by themselves alone: the rest of the mesh could not be read to shade them"#;
    assert!(stderr(&o).contains(alone) && stderr(&o).contains("no TEXCOORD_0"), "{}", stderr(&o));
    // A mesh with no texture given as the texture: said so, not "unknown image format".
    let bare = gltf_triangle(&dir, "bare", [1.0; 3]);
    let obj = dir.join("tri.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n").unwrap();
    for (mesh, problem) in [
        (&bare, "its primitives have no base-colour texture; give the texture as an image file"),
        (&obj, "is a mesh, not an image; give its texture"),
    ] {
        let out = dir.join("never.exr");
        let o =
            relume(&["delight", "--mesh", s(mesh), "--radiance", s(mesh), "--probe", s(&sky), "-o", s(&out)]);
        assert_fails(&o, s(mesh), problem);
    }
}

#[test]
fn gltf_strips_and_fans_are_triangles_and_points_and_lines_are_skipped() {
    let dir = scratch("gltf-modes");
    // The unit square as a strip (zig-zag order) and as a fan (around its rim), both wound
    // counter-clockwise from +Z by glTF's rules; a point primitive beside them.
    let quad = |name: &str, mode: u32, corners: [[f32; 2]; 4]| {
        let mut bin = Vec::new();
        let (xyz, uv) = (corners.map(|c| [c[0], c[1], 0.0]), corners.map(|c| [c[0], 1.0 - c[1]]));
        for v in xyz.iter().flatten().chain(uv.iter().flatten()) {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        std::fs::write(dir.join(format!("{name}.bin")), &bin).unwrap();
        let primitive =
            |mode: u32| format!(r#"{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "mode": {mode}}}"#);
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
            "meshes": [{{"primitives": [{}, {}]}}],
            "buffers": [{{"uri": "{name}.bin", "byteLength": 80}}],
            "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 32}}],
            "accessors": [
              {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
              {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}}]}}"#,
            primitive(mode),
            primitive(0)
        );
        let path = dir.join(format!("{name}.gltf"));
        std::fs::write(&path, json).unwrap();
        path
    };
    let strip = quad("strip", 5, [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]);
    let fan = quad("fan", 6, [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
    for mesh in [strip, fan] {
        let out = dir.join(format!("{}-out", mesh.display()));
        let o =
            relume(&["raster", s(&mesh), "--normals", "flat", "--size", "8", "--gutter", "0", "-o", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("1 primitive of points or lines skipped"), "{}", stderr(&o));
        // Both halves of the square, each facing +Z: a strip read as a list would have one
        // triangle, and a strip read without its flips would face its second one away.
        let normals = read(&out.join("normal.exr"));
        assert!(normals.pixels().iter().all(|n| n[2] > 0.99), "{}: {:?}", mesh.display(), normals.pixels());
    }
}

#[test]
fn udim_tiles_are_named_when_several_and_picked_one_at_a_time() {
    let dir = scratch("udim");
    // Three quads side by side in x, one island each in tiles 1001, 1002 (u + 1) and 1011
    // (v + 1, with v upward as OBJ stores it and UDIM counts it).
    let mut obj = String::new();
    for (k, (du, dv)) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)].iter().enumerate() {
        let x = 2.0 * k as f32;
        obj += &format!("v {x} 0 0\nv {} 0 0\nv {} 1 0\nv {x} 1 0\n", x + 1.0, x + 1.0);
        for (u, v) in [(0.1, 0.1), (0.9, 0.1), (0.9, 0.6), (0.1, 0.6)] {
            obj += &format!("vt {} {}\n", u + du, v + dv);
        }
        let n = 4 * k + 1;
        obj += &format!("f {n}/{n} {}/{} {}/{} {}/{}\n", n + 1, n + 1, n + 2, n + 2, n + 3, n + 3);
    }
    let mesh = dir.join("tiles.obj");
    std::fs::write(&mesh, obj).unwrap();
    let raster = |extra: &[&str]| {
        let out = dir.join("out");
        let o = relume(
            &[&["raster", s(&mesh), "--size", "16", "--gutter", "0", "-o", s(&out)][..], extra].concat(),
        );
        (
            o.status.success().then(|| (read(&out.join("coverage.png")), read(&out.join("position.exr")))),
            stderr(&o),
        )
    };
    let (_, said) = raster(&[]);
    let several = "its UVs lie in 3 UDIM tiles (1001, 1002, 1011), and relume reads one texture for all of them; --udim 1001 picks";
    assert!(said.contains(several), "{said}");
    // Each tile's island lands on the same texels, and its texels hold its own quad.
    let mut coverages = Vec::new();
    for (tile, x) in [("1001", 0.5), ("1002", 2.5), ("1011", 4.5)] {
        // Refused if any UV of the tile's faces were left outside [0, 1].
        let Some((coverage, position)) = raster(&["--udim", tile, "--uv-outside", "error"]).0 else {
            panic!("--udim {tile}: {}", raster(&["--udim", tile, "--uv-outside", "error"]).1)
        };
        let said = raster(&["--udim", tile]).1;
        assert!(!said.contains("UDIM tiles"), "{said}");
        let covered: Vec<usize> = (0..256).filter(|&i| coverage.pixels()[i][0] > 0.5).collect();
        let mean =
            covered.iter().map(|&i| position.pixels()[i][0] as f64).sum::<f64>() / covered.len() as f64;
        assert!((mean - x).abs() < 0.05, "tile {tile}: mean x {mean}");
        coverages.push(covered);
    }
    assert!(coverages[0].len() > 50 && coverages.iter().all(|c| *c == coverages[0]), "{coverages:?}");
    // The visibility pass of one tile is shaded by the whole mesh: six triangles, not two.
    let maps = dir.join("maps");
    let o = relume(&["visibility", "--mesh", s(&mesh), "--udim", "1002", "--size", "16", "-o", s(&maps)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&maps.join("report.json"))["visibility"]["triangles"], 6);
    assert!(
        stderr(&o).contains("the faces --udim 1002 picks are shaded by the whole mesh"),
        "{}",
        stderr(&o)
    );
    let (none, said) = raster(&["--udim", "1003"]);
    assert!(
        none.is_none()
            && said.contains("no faces in UDIM tile 1003 (its faces lie in tiles 1001, 1002, 1011)"),
        "{said}"
    );
    let (none, said) = raster(&["--udim", "999"]);
    assert!(none.is_none() && said.contains("a UDIM tile is a number from 1001 to 1999, got 999"), "{said}");
    // Nor is a stray island: 100 quads in tile 1001 and one in 1002, under 1% of the faces.
    let mut stray = String::new();
    for k in 0..101 {
        let (x, u) = (k as f32, if k == 100 { 1.2 } else { 0.005 * k as f32 });
        stray += &format!("v {x} 0 0\nv {} 0 0\nv {} 1 0\nv {x} 1 0\n", x + 1.0, x + 1.0);
        stray += &format!("vt {u} 0.1\nvt {} 0.1\nvt {} 0.2\nvt {u} 0.2\n", u + 0.004, u + 0.004);
        let n = 4 * k + 1;
        stray += &format!("f {n}/{n} {}/{} {}/{} {}/{}\n", n + 1, n + 1, n + 2, n + 2, n + 3, n + 3);
    }
    std::fs::write(dir.join("stray.obj"), stray).unwrap();
    let o = relume(&["raster", s(&dir.join("stray.obj")), "--size", "16", "-o", s(&dir.join("stray"))]);
    assert!(o.status.success() && !stderr(&o).contains("UDIM"), "{}", stderr(&o));
    // A texture repeated three times across one face spreads over tiles, but is not UDIM.
    let repeated = dir.join("repeated.obj");
    std::fs::write(
        &repeated,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 3 0\nvt 3 3\nvt 0 3\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    let o = relume(&["raster", s(&repeated), "--size", "16", "-o", s(&dir.join("repeated"))]);
    assert!(o.status.success() && !stderr(&o).contains("UDIM"), "{}", stderr(&o));
}

#[test]
fn an_obj_whose_materials_use_several_textures_is_warned_of() {
    let dir = scratch("obj-materials");
    let obj = dir.join("parts.obj");
    std::fs::write(
        &obj,
        "mtllib parts.mtl\no Body\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n\
         usemtl skin\nf 1/1 2/2 3/3\no Eyes\nusemtl glass\nf 2/2 4/4 3/3\n",
    )
    .unwrap();
    let raster = |extra: &[&str]| {
        let o = relume(&[&["raster", s(&obj), "--size", "8", "-o", s(&dir.join("out"))][..], extra].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o).contains("its materials name")
    };
    let library = dir.join("parts.mtl");
    // Blender writes `map_Kd` with its options first.
    std::fs::write(
        &library,
        "newmtl skin\nKd 1 1 1\nmap_Kd -s 1 1 1 body.png\nnewmtl glass\nmap_Kd eyes.png\n",
    )
    .unwrap();
    let o = relume(&["raster", s(&obj), "--size", "8", "-o", s(&dir.join("out"))]);
    let said = "its materials name 2 textures (skin: body.png, glass: eyes.png), and relume reads one";
    assert!(stderr(&o).contains(said), "{}", stderr(&o));
    assert!(stderr(&o).contains("; --material skin picks one material's faces"), "{}", stderr(&o));
    assert!(!raster(&["--object", "Eyes"]), "one part, one texture");
    // One texture page, picked by its material: the faces of the other are left out, as a
    // photogrammetry export's pages are baked one at a time.
    let covered = |extra: &[&str]| {
        assert!(!raster(extra), "one material, one texture: {extra:?}");
        let coverage = read(&dir.join("out/coverage.png"));
        coverage.pixels().iter().map(|c| c[0] > 0.5).collect::<Vec<bool>>()
    };
    let (glass, eyes, all) = (covered(&["--material", "glass"]), covered(&["--object", "Eyes"]), raster(&[]));
    assert!(all);
    assert_eq!(glass, eyes, "the glass material's faces are the Eyes object's");
    assert!(glass.iter().any(|c| *c) && glass != covered(&["--material", "skin"]));
    let o = relume(&["raster", s(&obj), "--material", "metal", "--size", "8", "-o", s(&dir.join("out"))]);
    assert_fails(&o, "parts.obj", r#"no faces of a material named "metal" (found ["skin", "glass"])"#);
    // The faces left out shade the page, but their light is not in its texture: said where
    // the pass runs.
    let (sky, capture) = (dir.join("sky.pfm"), dir.join("page.pfm"));
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    write(&capture, &HdrImage::filled(8, 8, [0.5; 3]));
    let delight = |visibility: &str| {
        let out = dir.join("albedo.exr");
        let args = ["delight", "--mesh", s(&obj), "--material", "glass", "--radiance", s(&capture)];
        let o =
            relume(&[&args[..], &["--probe", s(&sky), "--visibility", visibility, "-o", s(&out)]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let traced = r#"the faces --material "glass" picks are shaded by the whole mesh, but the light the rest throws on them is not in their texture"#;
    assert!(delight("on").contains(traced), "{}", delight("on"));
    assert!(!delight("off").contains("shaded by the whole mesh"), "{}", delight("off"));
    std::fs::write(&library, "newmtl skin\nmap_Kd atlas.png\nnewmtl glass\nmap_Kd atlas.png\n").unwrap();
    assert!(!raster(&[]), "two materials sharing an atlas");
    // One mtllib line may name several libraries.
    let text = std::fs::read_to_string(&obj).unwrap();
    std::fs::write(&obj, text.replace("mtllib parts.mtl", "mtllib skin.mtl glass.mtl")).unwrap();
    std::fs::write(dir.join("skin.mtl"), "newmtl skin\nmap_Kd body.png\n").unwrap();
    std::fs::write(dir.join("glass.mtl"), "newmtl glass\nmap_Kd eyes.png\n").unwrap();
    assert!(raster(&[]), "two libraries on one line");
    std::fs::write(&obj, text).unwrap();
    std::fs::remove_file(&library).unwrap();
    assert!(!raster(&[]), "no library: nothing known of the textures");
    // A library that is a FIFO no one writes is passed over, not waited on for ever.
    assert!(std::process::Command::new("mkfifo").arg(&library).status().unwrap().success());
    let out = dir.join("fifo-out");
    let mut run = std::process::Command::new(env!("CARGO_BIN_EXE_relume"))
        .args(["raster", s(&obj), "--size", "8", "-o", s(&out)])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(20);
    while run.try_wait().unwrap().is_none() && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let finished = run.try_wait().unwrap();
    let _ = run.kill();
    assert!(finished.is_some_and(|s| s.success()), "blocked on the FIFO library: {finished:?}");
}

#[test]
fn gltf_object_picks_a_node_its_mesh_or_a_named_parent_with_its_children() {
    let dir = scratch("gltf-object");
    write_triangle_bin(&dir, "scene");
    // A car (an empty) holding a body and a wheel, a lamp beside it, and a camera.
    let primitive = r#"{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}}]"#;
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 3, 4]}}],
        "nodes": [{{"name": "Car", "children": [1, 2]}}, {{"name": "Body", "mesh": 0}},
          {{"name": "Wheel", "mesh": 0, "translation": [2, 0, 0]}},
          {{"name": "Lamp", "mesh": 1, "translation": [0, 2, 0]}}, {{"name": "Cam"}}],
        "meshes": [{primitive}, "name": "Shell"}}, {primitive}, "name": "Bulb"}}],
        "buffers": [{{"uri": "scene.bin", "byteLength": 60}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "accessors": [
          {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
          {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}]}}"#
    );
    let gltf = dir.join("scene.gltf");
    std::fs::write(&gltf, json).unwrap();
    let raster = |object: &str| {
        let out = dir.join(format!("out-{object}"));
        let o = relume(&["raster", s(&gltf), "--object", object, "--size", "8", "-o", s(&out)]);
        (o, out.join("report.json"))
    };
    for (object, triangles) in [("Car", 2), ("Body", 1), ("Shell", 2), ("Bulb", 1), ("Lamp", 1)] {
        let (o, report) = raster(object);
        assert!(o.status.success(), "{object}: {}", stderr(&o));
        assert_eq!(read_json(&report)["triangles"], triangles, "{object}");
    }
    let (o, _) = raster("Truck");
    assert_fails(&o, "scene.gltf", r#"no node or mesh named "Truck" (found ["Body", "Bulb", "Cam", "Car""#);
    let (o, _) = raster("Cam");
    assert_fails(&o, "scene.gltf", r#"the node or mesh named "Cam" holds no triangles"#);
}

#[test]
fn obj_polygons_are_triangulated_within_their_outline_and_faces_without_uvs_are_skipped() {
    let dir = scratch("obj-polygons");
    // An L covering three quarters of the square, its corners listed from (1, 0): a fan from
    // there reaches outside the L.
    let l = [(1.0, 0.0), (1.0, 0.5), (0.5, 0.5), (0.5, 1.0), (0.0, 1.0), (0.0, 0.0)];
    let mut text = String::new();
    for (x, y) in l {
        text.push_str(&format!("v {x} {y} 0\nvt {x} {y}\n"));
    }
    text.push_str("f 1/1 2/2 3/3 4/4 5/5 6/6\n");
    // What tools also write: a face without UVs, a line and a point.
    text.push_str("v 2 2 0\nf 1 2 7\nl 1 2\np 3\n");
    let obj = dir.join("l.obj");
    std::fs::write(&obj, text).unwrap();
    let out = dir.join("raster");
    let o = relume(&["raster", s(&obj), "--size", "80", "--gutter", "0", "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&out.join("report.json"));
    // 3/4 of 80 × 80, every texel once.
    assert_eq!(
        (r["texels_covered"].as_u64(), r["texels_overlapping"].as_u64()),
        (Some(4800), Some(0)),
        "{r}"
    );
    let warnings = r["warnings"].to_string();
    assert!(
        warnings.contains("1 face has no texture coordinates") && warnings.contains("2 point and line"),
        "{warnings}"
    );
    // The file has no `o` or `g` line, so --object has nothing to pick, and says so.
    let o = relume(&["raster", s(&obj), "--object", "L", "--size", "8", "-o", s(&dir.join("named"))]);
    assert_fails(&o, "l.obj", r#"no object or group named "L" (the file names none)"#);
}

/// A 64 × 32 lat-long EXR written by the exr crate with its data window at `origin` and of
/// `size`, inside a 64 × 32 display window: a cropped render or an overscan.
fn exr_with_window(path: &Path, origin: (i32, i32), size: (usize, usize)) {
    use exr::prelude::{
        Encoding, Image, ImageAttributes, IntegerBounds, Layer, LayerAttributes, SpecificChannels, Vec2,
        WritableImage,
    };
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| (1.0f32 + p.x() as f32, 2.0f32, 3.0f32));
    let attributes =
        LayerAttributes { layer_position: Vec2(origin.0, origin.1), ..LayerAttributes::default() };
    let layer = Layer::new(size, attributes, Encoding::FAST_LOSSLESS, channels);
    let image = Image::new(ImageAttributes::new(IntegerBounds::new(Vec2(0, 0), Vec2(64, 32))), layer);
    image.write().to_file(path).unwrap();
}

#[test]
fn an_exr_data_window_is_placed_in_its_display_window() {
    let dir = scratch("exr-windows");
    let cropped = dir.join("cropped.exr");
    exr_with_window(&cropped, (16, 8), (32, 16));
    let o = relume(&["probe", "info", s(&cropped), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1536 pixels (75.0%) have no data"), "{}", stderr(&o));
    let image = read(&cropped);
    assert_eq!((image.width(), image.height()), (64, 32));
    // The data window's first pixel lands at (16, 8); outside it, black.
    assert_eq!(
        (image.get(16, 8), image.get(0, 0), image.get(47, 23)),
        ([1.0, 2.0, 3.0], [0.0; 3], [32.0, 2.0, 3.0])
    );
    let overscan = dir.join("overscan.exr");
    exr_with_window(&overscan, (-4, -2), (72, 36));
    let image = read(&overscan);
    assert_eq!((image.width(), image.height(), image.get(0, 0)), (64, 32, [5.0, 2.0, 3.0]));
}

/// An f32 channel of `w × h` samples.
fn exr_channel(
    name: &str,
    w: usize,
    h: usize,
    f: impl Fn(usize) -> f32,
) -> exr::prelude::AnyChannel<exr::prelude::FlatSamples> {
    exr::prelude::AnyChannel::new(name, exr::prelude::FlatSamples::F32((0..w * h).map(f).collect()))
}

#[test]
fn exr_parts_layers_and_luminance_chroma_are_read_as_rgb() {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, ImageAttributes, Layer, LayerAttributes,
        WritableImage,
    };
    let dir = scratch("exr-layers");
    let (w, h) = (64, 32);
    let layer = |name: Option<&str>, channels: Vec<AnyChannel<FlatSamples>>| {
        let attributes = name.map_or_else(LayerAttributes::default, LayerAttributes::named);
        Layer::new((w, h), attributes, Encoding::FAST_LOSSLESS, AnyChannels::sort(channels.into()))
    };
    let rgb = |prefix: &str, v: [f32; 3]| {
        ["R", "G", "B"]
            .iter()
            .zip(v)
            .map(|(c, v)| exr_channel(&format!("{prefix}{c}"), w, h, move |_| v))
            .collect()
    };
    // Two parts, as a compositor writes: depth first, then the beauty.
    let parts = dir.join("parts.exr");
    let depth = layer(Some("depth"), vec![exr_channel("Z", w, h, |_| 7.0)]);
    let beauty = layer(Some("beauty"), rgb("", [0.25, 0.5, 1.0]));
    Image::from_layers(ImageAttributes::with_size((w, h)), vec![depth, beauty])
        .write()
        .to_file(&parts)
        .unwrap();
    assert_eq!(read(&parts).get(3, 3), [0.25, 0.5, 1.0]);
    // One part with Blender's layer-prefixed channels.
    let blender = dir.join("blender.exr");
    let mut channels = rgb("ViewLayer.Combined.", [0.1, 0.2, 0.3]);
    channels.extend(rgb("ViewLayer.Shadow.", [0.7, 0.8, 0.9]));
    Image::from_layer(layer(None, channels)).write().to_file(&blender).unwrap();
    let o = relume(&["probe", "info", s(&blender), "--json"]);
    assert!(o.status.success() && stderr(&o).contains("ViewLayer.Shadow"), "{}", stderr(&o));
    let shadow = info(&blender, &["--layer", "ViewLayer.Shadow"]);
    assert!((shadow["mean"][2].as_f64().unwrap() - 0.9).abs() < 1e-6, "{shadow}");
    assert_fails(
        &relume(&["probe", "info", s(&blender), "--layer", "Beauty"]),
        "blender.exr",
        "no layer named",
    );
    // A plain RGB file has no layer to name, and the message says so rather than "[]".
    let plain = dir.join("plain.exr");
    Image::from_layer(layer(None, rgb("", [0.5; 3]))).write().to_file(&plain).unwrap();
    assert_fails(
        &relume(&["probe", "info", s(&plain), "--layer", "Beauty"]),
        "plain.exr",
        "no layer named \"Beauty\" (the file has only unnamed channels)",
    );
    // Luminance-chroma, Y = w·RGB, RY = (R − Y)/Y, BY = (B − Y)/Y.
    // Rec.709's luminance weights to the precision OpenEXR derives them from its primaries.
    let (r, g, b) = (0.8f32, 0.4f32, 0.2f32);
    let y = 0.212_639 * r + 0.715_169 * g + 0.072_192 * b;
    let yca = dir.join("yca.exr");
    let channels = vec![
        exr_channel("Y", w, h, |_| y),
        exr_channel("RY", w, h, |_| (r - y) / y),
        exr_channel("BY", w, h, |_| (b - y) / y),
    ];
    Image::from_layer(layer(None, channels)).write().to_file(&yca).unwrap();
    let p = read(&yca).get(10, 10);
    assert!((p[0] - r).abs() < 1e-5 && (p[1] - g).abs() < 1e-5 && (p[2] - b).abs() < 1e-5, "{p:?}");
}

/// An APP1 segment holding an EXIF IFD with one entry: the orientation.
fn exif_orientation(value: u16) -> Vec<u8> {
    let mut tiff = b"II*\0".to_vec();
    tiff.extend_from_slice(&8u32.to_le_bytes());
    tiff.extend_from_slice(&1u16.to_le_bytes());
    tiff.extend_from_slice(&0x0112u16.to_le_bytes());
    tiff.extend_from_slice(&3u16.to_le_bytes());
    tiff.extend_from_slice(&1u32.to_le_bytes());
    tiff.extend_from_slice(&value.to_le_bytes());
    tiff.extend_from_slice(&[0, 0, 0, 0, 0, 0]);
    let mut segment = vec![0xff, 0xe1];
    segment.extend_from_slice(&((2 + 6 + tiff.len()) as u16).to_be_bytes());
    segment.extend_from_slice(b"Exif\0\0");
    segment.extend_from_slice(&tiff);
    segment
}

#[test]
fn a_rotated_jpeg_is_turned_upright_by_its_exif_orientation() {
    let dir = scratch("jpeg-orientation");
    // Upright: a 64 × 32 lat-long, bright in its left half. The camera stores it turned 90°
    // counter-clockwise and says "rotate 90° clockwise to view" (orientation 6).
    let upright = image::RgbImage::from_fn(64, 32, |x, _| {
        if x < 32 { image::Rgb([230, 230, 230]) } else { image::Rgb([20, 20, 20]) }
    });
    let stored = image::imageops::rotate270(&upright);
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 100).encode_image(&stored).unwrap();
    let mut with_exif = jpeg[..2].to_vec();
    with_exif.extend(exif_orientation(6));
    with_exif.extend_from_slice(&jpeg[2..]);
    let path = dir.join("rotated.jpg");
    std::fs::write(&path, &with_exif).unwrap();
    let v = info(&path, &[]);
    assert_eq!(
        (v["width"].as_u64(), v["height"].as_u64(), v["mapping"].as_str()),
        (Some(64), Some(32), Some("latlong"))
    );
    let read_back = read(&path);
    assert!(
        read_back.get(8, 16)[0] > 0.7 && read_back.get(56, 16)[0] < 0.05,
        "{:?} {:?}",
        read_back.get(8, 16),
        read_back.get(56, 16)
    );
}

#[test]
fn a_glb_s_own_base_colour_texture_is_the_capture() {
    let Some(duck) = relume_testkit::shared("meshes/duck/Duck.glb") else { return };
    let dir = scratch("glb-texture");
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    let (albedo, conf) = (dir.join("albedo.exr"), dir.join("confidence.exr"));
    let o = relume(&[
        "delight",
        "--mesh",
        s(&duck),
        "--radiance",
        s(&duck),
        "--probe",
        s(&sky),
        "-o",
        s(&albedo),
        "--confidence",
        s(&conf),
        "--pixel-type",
        "float",
        "--clip-level",
        "off",
        // The texture is an albedo with no shading in it: the paper's model.
        "--visibility",
        "off",
    ]);
    // The duck is yellow: red and green sit at 255 on 86% of its texels, a saturated colour
    // that the default clip level would refuse to solve.
    assert!(o.status.success(), "{}", stderr(&o));
    // Under a sky of radiance 1, E/π = 1: the albedo is the embedded texture itself.
    let (bytes, _) = relume_raster::base_color(&duck, &Default::default()).unwrap().unwrap().image.unwrap();
    let texture = io::decode_image(&bytes, "duck texture", &ReadOptions::default()).unwrap().image;
    let (albedo, conf) = (read(&albedo), read(&conf));
    assert_eq!((albedo.width(), albedo.height()), (texture.width(), texture.height()));
    // Most of the duck's UV islands overlap (its halves share texels), which halves the
    // confidence there: every solved texel counts.
    let keep: Vec<bool> = conf.pixels().iter().map(|c| c[0] > 0.0).collect();
    assert!(keep.iter().filter(|k| **k).count() > 10_000);
    relume_testkit::RelErrors::of(albedo.pixels(), texture.pixels(), Some(&keep)).check(
        "the duck's albedo against its texture",
        &[relume_testkit::Check::percentile(99.0, 0.011, "auto's 1% on a constant sky")],
    );
}

#[test]
fn a_saturated_colour_is_clipped_by_default_and_solved_with_clip_level_off() {
    let dir = scratch("saturated");
    let (mesh, _) = sphere(&dir);
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    // A red surface reflecting exactly the top of the 8-bit range: saturated, not over-exposed.
    let png = dir.join("red.png");
    let clamp = WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..WriteOptions::default() };
    io::write_image(&png, &HdrImage::filled(64, 32, [1.0, 0.2, 0.2]), &clamp).unwrap();
    let albedo = dir.join("albedo.exr");
    let base = ["delight", "--mesh", s(&mesh), "--radiance", s(&png), "--probe", s(&sky), "-o", s(&albedo)];
    let o = relume(&base);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("--clip-level off"), "{}", stderr(&o));
    let report = dir.join("report.json");
    let o = relume(
        &[&base[..], &["--clip-level", "off", "--report", s(&report), "--pixel-type", "float"]].concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r = read_json(&report);
    assert_eq!(r["texels"]["clipped"], 0, "{r}");
    let a = r["albedo"]["mean"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>();
    // Red 1 and the green code of 0.2 (sRGB 124: 0.2016), over E/π = 1 within auto's 1%.
    assert!((a[0] - 1.0).abs() < 0.011 && (a[1] - 0.2016).abs() < 0.003, "{a:?}");
    // An HDR capture has no codes: a typed clip level changes nothing, which is said.
    let exr = dir.join("red.exr");
    write(&exr, &HdrImage::filled(64, 32, [1.0, 0.2, 0.2]));
    let hdr = ["delight", "--mesh", s(&mesh), "--radiance", s(&exr), "--probe", s(&sky), "-o", s(&albedo)];
    let unused = "--clip-level is not used: ";
    let o = relume(&[&hdr[..], &["--clip-level", "250"]].concat());
    assert!(
        o.status.success() && stderr(&o).contains(&format!("{unused}{} is HDR", s(&exr))),
        "{}",
        stderr(&o)
    );
    let o = relume(&hdr);
    assert!(o.status.success() && !stderr(&o).contains(unused), "{}", stderr(&o));
    let o = relume(&[&base[..], &["--clip-level", "250"]].concat());
    assert!(o.status.success() && !stderr(&o).contains(unused), "{}", stderr(&o));
}

#[test]
fn a_tiff_texture_is_read_as_its_samples_say() {
    let dir = scratch("tiff-texture");
    let (mesh, _) = sphere(&dir);
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    // The same light as a float TIFF, which the image crate writes, and as an EXR.
    let light = image::Rgb32FImage::from_fn(64, 32, |x, y| {
        image::Rgb([0.3 + x as f32 / 200.0, 0.5, 0.2 + y as f32 / 100.0])
    });
    let tiff = dir.join("capture.tif");
    image::DynamicImage::from(light.clone()).save(&tiff).unwrap();
    let exr = dir.join("capture.exr");
    write(&exr, &HdrImage::new(64, 32, light.pixels().map(|p| p.0).collect()).unwrap());
    let delight = |radiance: &Path, name: &str| {
        let out = dir.join(name);
        let base =
            ["delight", "--mesh", s(&mesh), "--radiance", s(radiance), "--probe", s(&sky), "-o", s(&out)];
        let o = relume(&[&base[..], &["--pixel-type", "float", "--visibility", "off"]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        (read(&out), stderr(&o))
    };
    // It was "unknown image format".
    let ((from_tiff, said), (from_exr, _)) = (delight(&tiff, "a_tiff.exr"), delight(&exr, "a_exr.exr"));
    assert_eq!(from_tiff.pixels(), from_exr.pixels());
    assert!(!said.contains("clipped"), "{said}");
    // 16 bits are sRGB codes, as a PNG's are.
    let codes =
        image::ImageBuffer::from_fn(64, 32, |x, _| image::Rgb([20000u16 + 100 * x as u16, 30000, 40000]));
    let (tiff16, png16) = (dir.join("codes.tif"), dir.join("codes.png"));
    image::DynamicImage::ImageRgb16(codes.clone()).save(&tiff16).unwrap();
    image::DynamicImage::ImageRgb16(codes).save(&png16).unwrap();
    assert_eq!(delight(&tiff16, "a16_tiff.exr").0.pixels(), delight(&png16, "a16_png.exr").0.pixels());
}

#[test]
fn uvs_outside_the_unit_square_wrap_by_default_clip_or_are_refused() {
    let dir = scratch("uv-outside");
    // A quad from u = −0.25 to 0.75: wrapped, it covers the whole texture once.
    let obj = dir.join("shifted.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt -0.25 0\nvt 0.75 0\nvt 0.75 1\nvt -0.25 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let raster = |extra: &[&str]| {
        let out = dir.join("raster");
        let o =
            relume(&[&["raster", s(&obj), "--size", "16", "--gutter", "0", "-o", s(&out)], extra].concat());
        (o, out.join("report.json"))
    };
    let (o, report) = raster(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("2 triangles cross the texture's border"), "{}", stderr(&o));
    let r = read_json(&report);
    assert_eq!((r["texels_covered"].as_u64(), r["triangles_crossing_border"].as_u64()), (Some(256), Some(2)));
    let (o, report) = raster(&["--uv-outside", "clip"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read_json(&report)["texels_covered"], 16 * 12);
    assert_fails(&raster(&["--uv-outside", "error"]).0, "shifted.obj", "2 texture coordinates lie outside");
    // The old flag still reads.
    assert!(raster(&["--uv-wrap"]).0.status.success());
}
