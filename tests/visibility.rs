//! The mesh's own shadows through the CLI: `relume visibility`'s maps, relighting and a camera
//! view of Spot against Mitsuba's shadowed bake, `auto` on a convex flat mesh (bit-identical to
//! `off`, no ray), and meshes with holes.

#[path = "support/run.rs"]
mod run;

use std::path::{Path, PathBuf};

use relume_probe::HdrImage;
use relume_probe::io::{self, ReadOptions, WriteOptions};
use run::{assert_fails, read_json, relume, s, scratch, stderr};

fn read(path: &Path) -> HdrImage {
    io::read_image(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")).image
}

fn write(path: &Path, image: &HdrImage) {
    io::write_image(path, image, &WriteOptions::default()).unwrap();
}

/// Mean |a − b| / b over the channels where `weight` is positive and `b` above `least`.
fn mean_relative(a: &HdrImage, b: &HdrImage, weight: &[f32], least: f32) -> (f64, usize) {
    let (mut sum, mut n) = (0.0, 0);
    for i in 0..weight.len() {
        if weight[i] <= 0.0 {
            continue;
        }
        for c in 0..3 {
            let (x, y) = (a.pixels()[i][c], b.pixels()[i][c]);
            if y > least {
                sum += ((x - y) / y).abs() as f64;
                n += 1;
            }
        }
    }
    (sum / n.max(1) as f64, n)
}

/// Spot's true albedo relit under the bake's probe by `relume relight` with `flags`, no gutter:
/// the relit texture, its report, and the bake's folder with its interior mask (1 inside).
fn relight_bake(name: &str, flags: &[&str]) -> Option<(HdrImage, serde_json::Value, PathBuf, Vec<f32>)> {
    let dir = relume_testkit::shared("refs/bake/spot")?;
    let probe = relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr")?;
    let work = scratch(name);
    let (relit, report) = (work.join("relit.exr"), work.join("report.json"));
    let (mesh, albedo) = (dir.join("mesh_used.obj"), dir.join("texel_albedo.exr"));
    let args =
        ["relight", "--mesh", s(&mesh), "--normals", "file", "--albedo", s(&albedo), "--probe", s(&probe)];
    let out = ["--gutter", "0", "-o", s(&relit), "--report", s(&report)];
    let o = relume(&[&args[..], flags, &out].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let mask = read(&dir.join("texel_mask.exr"))
        .pixels()
        .iter()
        .map(|p| if p[0] > 0.999 { 1.0 } else { 0.0 })
        .collect();
    Some((read(&relit), read_json(&report), dir, mask))
}

#[test]
fn relighting_the_true_albedo_with_visibility_reproduces_mitsubas_shadowed_bake() {
    let Some((relit, report, dir, mask)) =
        relight_bake("relight-bake", &["--visibility", "on", "--bounces", "0"])
    else {
        return;
    };
    let bake = read(&dir.join("kiara_1_dawn_vis_L.exr"));
    let (mean, n) = mean_relative(&relit, &bake, &mask, 1e-3);
    let (flat, _, _, _) = relight_bake("relight-bake-paper", &["--visibility", "off"]).unwrap();
    let (paper, _) = mean_relative(&flat, &bake, &mask, 1e-3);
    eprintln!(
        "relit Spot against Mitsuba's shadowed bake: {mean:.4} mean over {n} values ({paper:.4} without visibility)"
    );
    // Issue 14's bar: 2% mean. Measured 1.0%; the paper's model is off by 11%.
    assert!(mean < 0.02 && n > 300_000, "{mean} over {n}");
    assert!(paper > 3.0 * mean, "{paper} vs {mean}");
    assert_eq!(report["visibility"]["mode"], "on");
    assert!(report["visibility"]["rays"].as_u64().unwrap() > 0);
}

#[test]
fn relighting_the_true_albedo_with_bounces_reproduces_mitsubas_bake_with_all_bounces() {
    let Some((relit, r, dir, mask)) = relight_bake("relight-bake-gi", &["--visibility", "on"]) else {
        return;
    };
    let (gi, vis) = (read(&dir.join("kiara_1_dawn_gi_L.exr")), read(&dir.join("kiara_1_dawn_vis_L.exr")));
    let (mean, n) = mean_relative(&relit, &gi, &mask, 1e-3);
    let (direct_only, _) = mean_relative(&vis, &gi, &mask, 1e-3);
    eprintln!(
        "relit Spot with bounces against Mitsuba's bake with all bounces: {mean:.4} mean over {n} values ({direct_only:.4} for its direct-only bake); {}",
        r["interreflection"]["verdict"]
    );
    // Issue 15's bar: 2% mean. Measured 1.0%; direct light alone is 7.6% off.
    assert!(mean < 0.02 && n > 300_000, "{mean} over {n}");
    assert!(direct_only > 3.0 * mean, "{direct_only} vs {mean}");
    assert_eq!(r["interreflection"]["mode"], "auto");
    let residual = r["interreflection"]["residual"].as_f64().unwrap();
    assert!(residual < 1e-3 && r["interreflection"]["bounces"].as_u64().unwrap() <= 16, "{residual}");
}

#[test]
fn pages_relit_at_once_throw_their_light_on_each_other_as_the_whole_mesh_does() {
    let Some((whole, _, dir, mask)) = relight_bake("relight-bake-whole", &["--visibility", "on"]) else {
        return;
    };
    let probe = relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr").unwrap();
    let work = scratch("relight-bake-pages");
    let paged = work.join("paged.obj");
    run::cut_at_x(&dir.join("mesh_used.obj"), &paged);
    let albedo = dir.join("texel_albedo.exr");
    let relight = |tag: &str, texture: &[&str]| {
        let out = work.join(format!("{tag}.exr"));
        let base =
            ["relight", "--mesh", s(&paged), "--normals", "file", "--probe", s(&probe), "--visibility", "on"];
        let o = relume(&[&base[..], texture, &["--gutter", "0", "-o", s(&out)]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let pages = [format!("left={}", s(&albedo)), format!("right={}", s(&albedo))];
    relight("at_once", &["--page", &pages[0], "--page", &pages[1]]);
    relight("left", &["--material", "left", "--albedo", s(&albedo)]);
    relight("right", &["--material", "right", "--albedo", s(&albedo)]);
    // Both halves in one texture: each texel from the page whose faces lit it (gutter 0 leaves
    // the rest black).
    let joined = |a: &Path, b: &Path| {
        let (a, b) = (read(a), read(b));
        HdrImage::from_fn(a.width(), a.height(), |x, y| {
            if a.get(x, y) != [0.0; 3] { a.get(x, y) } else { b.get(x, y) }
        })
    };
    let together = joined(&work.join("at_once_left.exr"), &work.join("at_once_right.exr"));
    let apart = joined(&work.join("left.exr"), &work.join("right.exr"));
    let gi = read(&dir.join("kiara_1_dawn_gi_L.exr"));
    let ((at_once, n), (whole_error, _), (alone, _)) = (
        mean_relative(&together, &gi, &mask, 1e-3),
        mean_relative(&whole, &gi, &mask, 1e-3),
        mean_relative(&apart, &gi, &mask, 1e-3),
    );
    eprintln!(
        "Spot in two pages relit with bounces against Mitsuba's bake with all bounces: {at_once:.4} mean over {n} values at once, {whole_error:.4} whole, {alone:.4} a page at a time"
    );
    // Issue 15's bar, and the whole mesh's error to a tenth of a percent (measured: 1.02% and
    // 1.02%). A page at a time reads no light from the other page (measured: 2.16%).
    assert!(at_once < 0.02 && n > 300_000, "{at_once} over {n}");
    assert!((at_once - whole_error).abs() < 1e-3, "{at_once} against {whole_error}");
    assert!(alone > 1.5 * at_once, "{alone}");
}

#[test]
fn a_camera_view_with_visibility_matches_mitsubas_bake_seen_through_the_same_camera() {
    // The golden of tests/render.rs is a ray tracer without shadows; with them, the reference
    // is Mitsuba's shadowed bake shown as a texture through relume's camera, which carries no
    // lighting of its own, against the true albedo relit with visibility.
    let (Some(dir), Some(probe)) = (
        relume_testkit::shared("refs/bake/spot"),
        relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr"),
    ) else {
        return;
    };
    let work = scratch("render-bake");
    let camera = [
        "--eye",
        "2.2,0.8,1.6",
        "--target",
        "0,0,0.15",
        "--size",
        "160",
        "--spp",
        "4",
        "--background",
        "black",
    ];
    let mesh = dir.join("mesh_used.obj");
    let view = |surface: &[&str], name: &str| {
        let exr = work.join(format!("{name}.exr"));
        let args = ["render", "--mesh", s(&mesh), "--normals", "file", "--probe", s(&probe)];
        let o = relume(
            &[&args[..], surface, &camera, &["-o", s(&work.join(format!("{name}.png"))), "--exr", s(&exr)]]
                .concat(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        read(&exr)
    };
    let albedo = dir.join("texel_albedo.exr");
    let mitsuba = view(&["--texture", s(&dir.join("kiara_1_dawn_vis_L.exr"))], "mitsuba");
    let ours = view(&["--albedo", s(&albedo), "--visibility", "on", "--bounces", "0"], "ours");
    let paper = view(&["--albedo", s(&albedo), "--visibility", "off"], "paper");
    let lit: Vec<f32> = mitsuba.pixels().iter().map(|p| if p[1] > 1e-3 { 1.0 } else { 0.0 }).collect();
    let (mean, n) = mean_relative(&ours, &mitsuba, &lit, 1e-3);
    let (without, _) = mean_relative(&paper, &mitsuba, &lit, 1e-3);
    // With all bounces, against the bake with all bounces.
    let mitsuba_gi = view(&["--texture", s(&dir.join("kiara_1_dawn_gi_L.exr"))], "mitsuba-gi");
    let ours_gi = view(&["--albedo", s(&albedo), "--visibility", "on"], "ours-gi");
    let (gi, _) = mean_relative(&ours_gi, &mitsuba_gi, &lit, 1e-3);
    let (direct_only, _) = mean_relative(&ours, &mitsuba_gi, &lit, 1e-3);
    eprintln!(
        "Spot's view against Mitsuba's bake: {mean:.4} mean over {n} values ({without:.4} without visibility); with all bounces {gi:.4} ({direct_only:.4} with direct light only)"
    );
    // Texture-space agreement (1%) plus the camera's filtering of both textures: 3%.
    assert!(mean < 0.03 && n > 10_000, "{mean} over {n}");
    assert!(without > 2.0 * mean, "{without} vs {mean}");
    assert!(gi < 0.03 && direct_only > 2.0 * gi, "{gi} vs {direct_only}");
}

#[test]
fn auto_on_a_convex_flat_mesh_traces_nothing_and_matches_off_bit_for_bit() {
    let dir = scratch("convex-flat");
    let mesh = dir.join("sphere.obj");
    run::write_obj(&mesh, &relume_raster::uv_sphere(16, 32));
    let (texture, sky) = (dir.join("capture.exr"), dir.join("sky.pfm"));
    write(&texture, &HdrImage::filled(64, 32, [0.4, 0.3, 0.2]));
    let g = relume_probe::Geometry::new(relume_probe::Mapping::LatLong, 64, 32).unwrap();
    write(
        &sky,
        &HdrImage::from_fn(64, 32, |x, y| [1.0 + 4.0 * g.pixel_direction(x, y).unwrap().y().max(0.0); 3]),
    );
    let run = |visibility: &str| {
        let (out, report) =
            (dir.join(format!("albedo_{visibility}.exr")), dir.join(format!("{visibility}.json")));
        let args = [
            "delight",
            "--mesh",
            s(&mesh),
            "--normals",
            "flat",
            "--radiance",
            s(&texture),
            "--probe",
            s(&sky),
        ];
        let o = relume(
            &[&args[..], &["--visibility", visibility, "-o", s(&out), "--report", s(&report)]].concat(),
        );
        assert!(o.status.success(), "{}", stderr(&o));
        (std::fs::read(&out).unwrap(), read_json(&report))
    };
    let ((auto, report), (off, _)) = (run("auto"), run("off"));
    assert!(auto == off, "auto changed the albedo of a convex flat mesh");
    let v = &report["visibility"];
    assert_eq!(v["rays"], 0);
    assert_eq!(v["texels"]["traced"], 0);
    assert_eq!(v["verdict"], "no texel is shaded: visibility not needed");
}

#[test]
fn the_visibility_command_writes_its_maps_and_counts_holes() {
    let Some(obj) = relume_testkit::shared("meshes/spot/spot_triangulated.obj") else { return };
    let dir = scratch("visibility-maps");
    let out = dir.join("maps");
    let o = relume(&["visibility", "--mesh", s(&obj), "--size", "128", "-o", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["visibility_class.png", "ambient_occlusion.exr", "bent_normal.exr", "report.json"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let report = read_json(&out.join("report.json"));
    let (ao, bent) = (read(&out.join("ambient_occlusion.exr")), read(&out.join("bent_normal.exr")));
    // Spot is closed: nothing escapes through holes; its creases keep AO well below 1.
    assert_eq!(report["visibility"]["boundary_edges"], 0);
    let mean = report["ambient"]["mean_occlusion"].as_f64().unwrap();
    assert!((0.6..0.97).contains(&mean), "{mean}");
    for (a, b) in ao.pixels().iter().zip(bent.pixels()) {
        let length = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        assert!((0.0..=1.0).contains(&a[0]));
        assert!(length == 0.0 || (length - 1.0).abs() < 1e-3, "{b:?}");
    }
    // A lone quad: open on every side, with four boundary edges, and nothing above it.
    let quad = dir.join("quad.obj");
    let mesh = relume_raster::Mesh {
        positions: vec![
            glam::Vec3::ZERO,
            glam::Vec3::X,
            glam::Vec3::new(1.0, 0.0, -1.0),
            glam::Vec3::new(0.0, 0.0, -1.0),
        ],
        uvs: vec![
            glam::Vec2::new(0.0, 1.0),
            glam::Vec2::new(1.0, 1.0),
            glam::Vec2::new(1.0, 0.0),
            glam::Vec2::ZERO,
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    };
    run::write_obj(&quad, &mesh);
    let o = relume(&["visibility", "--mesh", s(&quad), "--size", "16", "-o", s(&dir.join("quad"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("not closed: 4 boundary edges"), "{}", stderr(&o));
    let ao = read(&dir.join("quad/ambient_occlusion.exr"));
    assert!(ao.pixels().iter().all(|p| p[0] == 1.0), "a lone quad sees the whole sky");
    // Past --max-triangles: refused before any work.
    let o =
        relume(&["visibility", "--mesh", s(&obj), "--max-triangles", "100", "-o", s(&dir.join("refused"))]);
    assert_fails(&o, "spot_triangulated.obj", "more than the limit of 100");
    assert!(!dir.join("refused/report.json").exists());
}

#[test]
fn a_material_picked_out_of_the_mesh_is_shaded_by_the_rest() {
    // A floor with a lid above it, each its own material, as two texture pages: the floor's
    // page, solved alone, is still shaded by the lid that --material left out.
    let dir = scratch("visibility-part");
    let obj = dir.join("scene.obj");
    std::fs::write(
        &obj,
        "v -2 0 2\nv 2 0 2\nv 2 0 -2\nv -2 0 -2\nv -1 0.5 -1\nv 1 0.5 -1\nv 1 0.5 1\nv -1 0.5 1\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
         usemtl floor\nf 1/1 2/2 3/3 4/4\nusemtl lid\nf 5/1 6/2 7/3 8/4\n",
    )
    .unwrap();
    let ambient = |extra: &[&str]| {
        let out = dir.join("maps");
        let o =
            relume(&[&["visibility", "--mesh", s(&obj), "--size", "32", "-o", s(&out)][..], extra].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        let mean = read_json(&out.join("report.json"))["ambient"]["mean_occlusion"].as_f64().unwrap();
        (mean, stderr(&o))
    };
    // Under the lid, a quarter of the floor loses most of the sky.
    let (floor, said) = ambient(&["--material", "floor"]);
    assert!((0.6..0.95).contains(&floor), "{floor}");
    let shaded =
        r#"the faces --material "floor" picks are shaded by the whole mesh, but the light the rest throws"#;
    assert!(said.contains(shaded), "{said}");
    // The lid faces down, at the floor that fills most of its view.
    let (lid, _) = ambient(&["--material", "lid"]);
    assert!(lid < 0.2, "{lid}");
    // Delighting the floor's page: the lid's light is not in the floor's texture.
    let (sky, capture) = (dir.join("sky.pfm"), dir.join("floor.pfm"));
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    write(&capture, &HdrImage::filled(32, 32, [0.5; 3]));
    let report = dir.join("delight.json");
    let o = relume(&[
        "delight",
        "--mesh",
        s(&obj),
        "--material",
        "floor",
        "--radiance",
        s(&capture),
        "--probe",
        s(&sky),
        "--visibility",
        "on",
        "-o",
        s(&dir.join("albedo.exr")),
        "--report",
        s(&report),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let hits = read_json(&report)["interreflection"]["outside_part_hits"].as_u64().unwrap();
    assert!(hits > 0, "{hits}");
}

#[test]
fn probe_flags_without_a_probe_are_named() {
    let dir = scratch("visibility-probe-flags");
    let mesh = dir.join("sphere.obj");
    run::write_obj(&mesh, &relume_raster::uv_sphere(8, 16));
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::filled(32, 16, [1.0; 3]));
    let maps = dir.join("maps");
    let pass = |extra: &[&str]| {
        let base = ["visibility", "--mesh", s(&mesh), "--size", "16", "-o", s(&maps)];
        let o = relume(&[&base[..], extra].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o).lines().find(|l| l.contains("not used")).map(|l| l.replace("relume: warning: ", ""))
    };
    // Each turned or scaled a probe there was none of, in silence; a default typed out too.
    let white = "not used: no --probe is given, and the pass classifies under a white sky";
    assert_eq!(
        pass(&["--yaw", "90", "--probe-scale", "2"]),
        Some(format!("--yaw and --probe-scale are {white}"))
    );
    assert_eq!(pass(&["--negatives", "keep"]), Some(format!("--negatives is {white}")));
    assert_eq!(pass(&["--yaw", "90", "--probe", s(&sky)]), None);
    assert_eq!(pass(&[]), None);
}
