//! `relume relight` and `relume render` as a black box, and Spot against a golden image that a
//! slow, independent path made: one ray per pixel centre intersected with every triangle, the
//! texture read bilinearly, and E/π by exact quadrature, with none of the renderer's code.
//!
//! `RELUME_BLESS=1 cargo test -p relume-cli --test render` rewrites the golden from that path.

#[path = "support/run.rs"]
mod run;

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use relume_prefilter::{ExactIrradiance, Irradiance};
use relume_probe::io::{self, ReadOptions, WriteOptions};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use relume_raster::{LoadOptions, Mesh, NormalSource};
use run::{assert_fails, read_json, relume, s, scratch, stderr};

fn read(path: &Path) -> HdrImage {
    io::read_image(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")).image
}

fn write(path: &Path, image: &HdrImage) {
    io::write_image(path, image, &WriteOptions::default()).unwrap();
}

/// A small scene on disk: a UV sphere OBJ, a constant albedo and a constant sky.
fn sphere_files(name: &str, albedo: [f32; 3], sky: [f32; 3]) -> (PathBuf, PathBuf, PathBuf, PathBuf) {
    let dir = scratch(name);
    // Without normals, so that the renderer computes its own.
    let mesh = relume_raster::Mesh { normals: Vec::new(), ..relume_raster::uv_sphere(24, 48) };
    let obj_path = dir.join("sphere.obj");
    run::write_obj(&obj_path, &mesh);
    let albedo_path = dir.join("albedo.exr");
    write(&albedo_path, &HdrImage::filled(64, 32, albedo));
    let sky_path = dir.join("sky.pfm");
    write(&sky_path, &HdrImage::filled(64, 32, sky));
    (dir, obj_path, albedo_path, sky_path)
}

/// Runs `relume COMMAND --mesh M --albedo A --probe P EXTRA…` on a sphere scene.
fn on_sphere(
    command: &str,
    (mesh, albedo, sky): (&Path, &Path, &Path),
    extra: &[&str],
) -> std::process::Output {
    // The closed forms ρ·L are the paper's model, with no shadow below the face planes.
    let mut args =
        vec![command, "--mesh", s(mesh), "--albedo", s(albedo), "--probe", s(sky), "--visibility", "off"];
    args.extend_from_slice(extra);
    relume(&args)
}

#[test]
fn relight_of_a_constant_albedo_under_a_constant_sky_is_rho_times_l() {
    let (dir, mesh, albedo, sky) = sphere_files("relight", [0.5, 0.25, 0.125], [2.0, 2.0, 4.0]);
    let out = dir.join("relit.exr");
    let report = dir.join("report.json");
    let o = on_sphere(
        "relight",
        (&mesh, &albedo, &sky),
        &["-o", s(&out), "--png", s(&dir.join("relit.png")), "--report", s(&report)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let relit = read(&out);
    // Covered texels and their gutter hold ρ·L; the rest of the texture is black.
    let lit = relit.pixels().iter().filter(|p| **p != [0.0; 3]).count();
    assert!(lit > 64 * 32 * 9 / 10, "{lit}");
    for p in relit.pixels().iter().filter(|p| **p != [0.0; 3]) {
        assert!((p[0] - 1.0).abs() < 2e-3 && (p[1] - 0.5).abs() < 1e-3 && (p[2] - 0.5).abs() < 1e-3, "{p:?}");
    }
    let r = read_json(&report);
    expect_test::expect_file!["snapshots/relight.json"].assert_eq(&run::redacted(&r, &dir));
}

#[test]
fn relight_to_a_png_is_the_preview_png_writes() {
    let (dir, mesh, albedo, sky) = sphere_files("relight-png", [0.5; 3], [1.0; 3]);
    let (out, preview) = (dir.join("relit.png"), dir.join("preview.png"));
    let flags = ["--exposure", "-3", "--tonemap", "reinhard"];
    let o = on_sphere("relight", (&mesh, &albedo, &sky), &[&["-o", s(&out)][..], &flags].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let linear = dir.join("relit.exr");
    let o = on_sphere(
        "relight",
        (&mesh, &albedo, &sky),
        &[&["-o", s(&linear), "--png", s(&preview)][..], &flags].concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // -o relit.png used to ignore --exposure and --tonemap, and wrote ACES at 0 EV.
    assert!(std::fs::read(&out).unwrap() == std::fs::read(&preview).unwrap());
}

#[test]
fn an_albedo_far_above_one_is_named_as_no_albedo() {
    // 1.4 is within delight's noise on a near-white texture (Spot's bake reaches 1.28); 2 is a
    // radiance or a probe given as the albedo.
    for (albedo, warned) in [(1.4, false), (2.0, true)] {
        let (dir, mesh, albedo_path, sky) = sphere_files("not-albedo", [0.5, albedo, 0.5], [1.0; 3]);
        for (command, out) in [("relight", "relit.exr"), ("render", "view.png")] {
            let out = dir.join(out);
            let mut extra = vec!["-o", s(&out)];
            if command == "render" {
                extra.extend(["--size", "16"]);
            }
            let o = on_sphere(command, (&mesh, &albedo_path, &sky), &extra);
            assert!(o.status.success(), "{}", stderr(&o));
            let says = stderr(&o).contains("albedo.exr: 2048 texels (100.0%) are above 1.5");
            assert_eq!(says, warned, "{command} with albedo {albedo}: {}", stderr(&o));
        }
    }
}

#[test]
fn render_shows_rho_times_l_on_the_object_and_the_probe_behind_it() {
    let (dir, mesh, albedo, sky) = sphere_files("render", [0.5; 3], [0.8, 0.4, 0.2]);
    let (png, exr) = (dir.join("view.png"), dir.join("view.exr"));
    let o = on_sphere(
        "render",
        (&mesh, &albedo, &sky),
        &[
            "--eye",
            "0,0,4",
            "--size",
            "33x33",
            "--spp",
            "4",
            "-o",
            s(&png),
            "--exr",
            s(&exr),
            "--tonemap",
            "none",
            "--report",
            s(&dir.join("render.json")),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    expect_test::expect_file!["snapshots/render.json"]
        .assert_eq(&run::redacted(&read_json(&dir.join("render.json")), &dir));
    let view = read(&exr);
    assert!(png.exists());
    let centre = view.get(16, 16);
    assert!((centre[0] - 0.4).abs() < 1e-3 && (centre[2] - 0.1).abs() < 1e-3, "{centre:?}");
    // The corner sees the sky itself.
    let corner = view.get(0, 0);
    assert!((corner[0] - 0.8).abs() < 1e-3 && (corner[2] - 0.2).abs() < 1e-3, "{corner:?}");
    // A black background instead.
    let o = on_sphere(
        "render",
        (&mesh, &albedo, &sky),
        &["--size", "32", "--background", "black", "-o", s(&png), "--exr", s(&exr)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(read(&exr).get(0, 0), [0.0; 3]);
}

#[test]
fn a_gltf_is_relit_with_its_own_base_colour_when_no_texture_is_given() {
    let (dir, mesh, _, sky) = sphere_files("own-texture", [0.5; 3], [1.0; 3]);
    // An OBJ carries none: the run says what to give.
    let o = relume(&[
        "render",
        "--mesh",
        s(&mesh),
        "--probe",
        s(&sky),
        "--size",
        "16",
        "-o",
        s(&dir.join("obj.png")),
    ]);
    assert_fails(&o, "sphere.obj", "give --albedo, the diffuse map to relight, or --texture");
    let Some(duck) = relume_testkit::shared("meshes/duck/Duck.glb") else { return };
    let view = |name: &str, extra: &[&str]| {
        let out = dir.join(name);
        let base =
            ["render", "--mesh", s(&duck), "--probe", s(&sky), "--size", "24", "--spp", "1", "-o", s(&out)];
        let o = relume(&[&base[..], extra].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read(out).unwrap()
    };
    // Its base colour is glTF's diffuse albedo: the same view as naming the file as --albedo.
    assert!(view("own.png", &[]) == view("named.png", &["--albedo", s(&duck)]));
    // And the same texture-space relight; an OBJ is told to give one.
    let relit = |name: &str, mesh: &Path, extra: &[&str]| {
        let out = dir.join(name);
        let base = ["relight", "--mesh", s(mesh), "--probe", s(&sky), "-o", s(&out)];
        (relume(&[&base[..], extra].concat()), out)
    };
    let ((own, a), (named, b)) =
        (relit("own.exr", &duck, &[]), relit("named.exr", &duck, &["--albedo", s(&duck)]));
    assert!(own.status.success() && named.status.success(), "{}{}", stderr(&own), stderr(&named));
    assert!(std::fs::read(a).unwrap() == std::fs::read(b).unwrap());
    assert_fails(&relit("obj.exr", &mesh, &[]).0, "sphere.obj", "give --albedo, the diffuse map to relight");
}

#[test]
fn a_scan_with_a_texture_per_page_is_drawn_page_by_page() {
    let dir = scratch("pages");
    // Two unit quads side by side facing +Z, one material each, with the same UVs.
    let obj = dir.join("pages.obj");
    std::fs::write(
        &obj,
        "v -1 0 0\nv 0 0 0\nv 0 1 0\nv -1 1 0\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
         vt 0.1 0.1\nvt 0.9 0.1\nvt 0.9 0.9\nvt 0.1 0.9\nvn 0 0 1\n\
         usemtl skin\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n\
         usemtl glass\nf 5/1/1 6/2/1 7/3/1\nf 5/1/1 7/3/1 8/4/1\n",
    )
    .unwrap();
    let (skin, glass) = ([0.8f32, 0.3, 0.2], [0.1f32, 0.2, 0.7]);
    let page = |name: &str, colour: [f32; 3]| {
        let path = dir.join(format!("{name}.pfm"));
        write(&path, &HdrImage::filled(16, 16, colour));
        format!("{name}={}", s(&path))
    };
    let (skin_page, glass_page) = (page("skin", skin), page("glass", glass));
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::filled(64, 32, [1.0; 3]));
    // Under a constant sky of 1, E/π is 1 on any face: each quad shows its own page's albedo.
    let view = |name: &str, mesh: &Path, extra: &[&str]| {
        let (png, exr, report) = (
            dir.join(format!("{name}.png")),
            dir.join(format!("{name}.exr")),
            dir.join(format!("{name}.json")),
        );
        let base = ["render", "--mesh", s(mesh), "--probe", s(&sky), "--eye", "0,0.5,4", "--size", "48"];
        let tail = ["--background", "black", "-o", s(&png), "--exr", s(&exr), "--report", s(&report)];
        let o = relume(&[&base[..], extra, &tail[..]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        (read(&exr), read_json(&report), stderr(&o))
    };
    // The quads' centres, at x = -0.5 and 0.5, fall near pixels 16 and 32 of 48 at 40 degrees.
    let shows = |image: &HdrImage, x: usize, expected: [f32; 3], within: f32| {
        let p = image.get(x, 24);
        assert!((0..3).all(|c| (p[c] - expected[c]).abs() <= within), "pixel {x}: {p:?}, not {expected:?}");
    };
    let (paged, report, _) = view("paged", &obj, &["--page", &skin_page, "--page", &glass_page]);
    shows(&paged, 16, skin, 1e-3);
    shows(&paged, 32, glass, 1e-3);
    let names: Vec<&str> =
        report["pages"].as_array().unwrap().iter().map(|p| p["page"].as_str().unwrap()).collect();
    assert_eq!(names, ["skin", "glass"]);
    assert!(report["pages"].as_array().unwrap().iter().all(|p| p["triangles"] == 2), "{report}");
    // The asset relume writes, drawn page by page from its own materials without a flag.
    let glb = dir.join("pages.glb");
    let o = relume(&["asset", "--mesh", s(&obj), "--page", &skin_page, "--page", &glass_page, "-o", s(&glb)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (asset, _, _) = view("asset", &glb, &[]);
    // 8-bit sRGB steps are under 0.5% of these values.
    shows(&asset, 16, skin, 0.01);
    shows(&asset, 32, glass, 0.01);
    // One page: the other's faces are not drawn, and the run says so.
    let (one, _, said) = view("one", &obj, &["--page", &skin_page]);
    shows(&one, 16, skin, 1e-3);
    shows(&one, 32, [0.0; 3], 0.0);
    assert!(said.contains("2 triangles of 4 lie in no page given and are not drawn"), "{said}");
}

/// The floor and the wall of `run::floor_and_wall` with their albedos, in one texture
/// (`one.pfm`) and a page each (`floor.pfm`, `wall.pfm`), under a bright sky over a dark ground
/// (`sky.pfm`): the two meshes and the sky.
fn floor_and_wall_scene(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let (one, two) = run::floor_and_wall(dir);
    let (floor, wall) = ([0.7f32, 0.6, 0.5], [0.5f32, 0.6, 0.8]);
    write(&dir.join("one.pfm"), &HdrImage::from_fn(64, 32, |x, _| if x < 32 { floor } else { wall }));
    write(&dir.join("floor.pfm"), &HdrImage::filled(32, 32, floor));
    write(&dir.join("wall.pfm"), &HdrImage::filled(32, 32, wall));
    let sky = dir.join("sky.pfm");
    write(&sky, &HdrImage::from_fn(64, 32, |_, y| if y < 16 { [2.0; 3] } else { [0.2; 3] }));
    (one, two, sky)
}

#[test]
fn pages_bounce_light_onto_each_other_as_one_texture_holding_both_does() {
    let dir = scratch("pages-bounce");
    // The floor and the wall once in one texture, once a page each.
    let (one, two, sky) = floor_and_wall_scene(&dir);
    let files = [one, two];
    let view = |name: &str, mesh: &Path, texture: &[&str]| {
        let [png, exr, report] = ["png", "exr", "json"].map(|ext| dir.join(format!("{name}.{ext}")));
        let base = ["render", "--mesh", s(mesh), "--probe", s(&sky), "--size", "48", "--background", "black"];
        let tail = ["-o", s(&png), "--exr", s(&exr), "--report", s(&report)];
        let o = relume(&[&base[..], texture, &tail[..]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        (read(&exr), read_json(&report))
    };
    let (whole, whole_report) = view("one", &files[0], &["--albedo", s(&dir.join("one.pfm"))]);
    let pages =
        [format!("floor={}", s(&dir.join("floor.pfm"))), format!("wall={}", s(&dir.join("wall.pfm")))];
    let (paged, paged_report) = view("two", &files[1], &["--page", &pages[0], "--page", &pages[1]]);
    // The light the mesh throws on itself is a real part of this view, in both.
    let share = |r: &serde_json::Value| r["interreflection"]["indirect_share_mean"].as_f64().unwrap();
    assert!(share(&whole_report) > 0.03, "{whole_report}");
    assert!((share(&paged_report) - share(&whole_report)).abs() < 1e-3, "{paged_report}");
    let differ = |a: &HdrImage, b: &HdrImage| {
        let total: f32 = a.pixels().iter().map(|p| p.iter().sum::<f32>()).sum();
        let diff: f32 = a
            .pixels()
            .iter()
            .zip(b.pixels())
            .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs()).sum::<f32>())
            .sum();
        diff / total
    };
    // The texels and the bounces are the same, and so is the view, but for float rounding in
    // the moved UVs (9e-9 of the light when this was written).
    assert!(differ(&whole, &paged) < 1e-5, "the pages' view differs by {}", differ(&whole, &paged));
    // A page whose UV island is wider than its texture makes no atlas: each page is traced
    // apart, and the run says what is lost.
    let outside = std::fs::read_to_string(&files[1]).unwrap().replacen("vt 0.9 0.1", "vt 1.2 0.1", 1);
    std::fs::write(&files[1], outside).unwrap();
    let o = relume(&[
        "render",
        "--mesh",
        s(&files[1]),
        "--probe",
        s(&sky),
        "--page",
        &pages[0],
        "--page",
        &pages[1],
        "--size",
        "16",
        "-o",
        s(&dir.join("apart.png")),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = stderr(&o);
    assert!(
        said.contains("light bounces within each page but not between pages (a UV island of page floor is wider than its texture, which one atlas cannot repeat, so the pages make no atlas)"),
        "{said}"
    );
}

#[test]
fn relight_writes_each_page_relit_at_once_as_one_texture_holding_both_is() {
    let dir = scratch("relight-pages");
    let (one, two, sky) = floor_and_wall_scene(&dir);
    let relight = |mesh: &Path, texture: &[&str], out: &Path| {
        let (png, report) = (out.with_extension("png"), dir.join("report.json"));
        let base = ["relight", "--mesh", s(mesh), "--probe", s(&sky), "-o", s(out), "--png", s(&png)];
        let o = relume(&[&base[..], texture, &["--report", s(&report)]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    relight(&one, &["--albedo", s(&dir.join("one.pfm"))], &dir.join("whole.exr"));
    let pages =
        [format!("floor={}", s(&dir.join("floor.pfm"))), format!("wall={}", s(&dir.join("wall.pfm")))];
    let said = relight(&two, &["--page", &pages[0], "--page", &pages[1]], &dir.join("relit.exr"));
    assert!(said.contains("relit 2 pages (32x32 and 32x32)"), "{said}");
    let whole = read(&dir.join("whole.exr"));
    // Each page as the one texture's half, its bounces from the other page included.
    for (k, name) in ["floor", "wall"].into_iter().enumerate() {
        assert!(dir.join(format!("relit_{name}.png")).exists(), "{name}'s preview");
        let page = read(&dir.join(format!("relit_{name}.exr")));
        let worst = (0..32 * 32)
            .map(|i| {
                let (p, w) = (page.pixels()[i], whole.get(32 * k + i % 32, i / 32));
                (0..3).map(|c| (p[c] - w[c]).abs()).fold(0.0f32, f32::max)
            })
            .fold(0.0f32, f32::max);
        // Measured 0: the page lies in the atlas as in the one texture.
        assert!(worst < 1e-4, "{name}: {worst}");
    }
    let r = read_json(&dir.join("report.json"));
    assert_eq!(r["pages"].as_array().unwrap().len(), 2, "{r}");
    assert!(r["interreflection"]["indirect_share_mean"].as_f64().unwrap() > 0.03, "{r}");
}

#[test]
fn a_turntable_writes_its_frames_and_an_animated_gif() {
    let (dir, mesh, albedo, sky) = sphere_files("turntable", [0.5; 3], [1.0; 3]);
    let png = dir.join("spin.png");
    let o = on_sphere(
        "render",
        (&mesh, &albedo, &sky),
        &["--size", "24", "--spp", "1", "--turntable", "5", "-o", s(&png)],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for k in 0..5 {
        assert!(dir.join(format!("spin_{k:03}.png")).exists(), "frame {k}");
    }
    let gif = std::fs::read(dir.join("spin.gif")).unwrap();
    assert_eq!(&gif[..6], b"GIF89a");
    // What the command line names only by the view's stem, the run names in full.
    let (first, last) = (dir.join("spin_000.png"), dir.join("spin_004.png"));
    let said = format!("; 5 turntable frames {} … {}, and {}", s(&first), s(&last), s(&dir.join("spin.gif")));
    assert!(stderr(&o).contains(&said), "{}", stderr(&o));
}

#[test]
fn relight_and_render_name_a_method_setting_nothing_reads() {
    let (dir, mesh, albedo, sky) = sphere_files("render-unused", [0.5; 3], [1.0; 3]);
    let files = (mesh.as_path(), albedo.as_path(), sky.as_path());
    let relit = dir.join("relit.exr");
    let view = dir.join("view.png");
    let out = dir.join("albedo_out.exr");
    let delight =
        ["delight", "--mesh", s(&mesh), "--radiance", s(&albedo), "--probe", s(&sky), "-o", s(&out)];
    // The raw texture alone runs no method at all.
    let raw = ["render", "--mesh", s(&mesh), "--texture", s(&albedo), "--probe", s(&sky), "-o", s(&view)];
    let runs = [
        on_sphere("relight", files, &["-o", s(&relit), "--level", "2"]),
        on_sphere("render", files, &["-o", s(&view), "--size", "16", "--method", "sh", "--level", "2"]),
        relume(&[&delight[..], &["--method", "exact", "--sources", "2"]].concat()),
        relume(&[&raw[..], &["--size", "16", "--order", "4"]].concat()),
        relume(
            &[
                &raw[..],
                &[
                    "--size",
                    "16",
                    "--method",
                    "sh",
                    "--tolerance",
                    "2%",
                    "--visibility",
                    "on",
                    "--bounces",
                    "2",
                ],
            ]
            .concat(),
        ),
    ];
    let expect = [
        "--level is not used: --method auto",
        "--level is not used by --method sh",
        "--sources is not used by --method exact",
        "--order is not used: without --albedo the view shows --texture as captured",
        "--method, --tolerance, --visibility and --bounces are not used: without --albedo",
    ];
    for (o, expect) in runs.iter().zip(expect) {
        assert!(o.status.success(), "{}", stderr(o));
        assert_eq!(stderr(o).matches("not used").count(), 1, "{}", stderr(o));
        assert!(stderr(o).contains(expect), "{}", stderr(o));
    }
}

#[test]
fn the_mesh_s_own_light_typed_with_visibility_off_is_named() {
    let (dir, mesh, albedo, sky) = sphere_files("light-without-pass", [0.5; 3], [1.0; 3]);
    let (m, a, p) = (s(&mesh), s(&albedo), s(&sky));
    let (relit, view, out) = (dir.join("relit.exr"), dir.join("view.png"), dir.join("albedo_out.exr"));
    let relight = ["relight", "--mesh", m, "--albedo", a, "--probe", p, "-o", s(&relit)];
    let render = ["render", "--mesh", m, "--albedo", a, "--probe", p, "-o", s(&view), "--size", "16"];
    let delight = ["delight", "--mesh", m, "--radiance", a, "--probe", p, "-o", s(&out)];
    let unused = |flag: &str| {
        format!("{flag} is not used: it needs the visibility pass, and --visibility off leaves it out")
    };
    let cases: [(&[&str], &[&str], Option<String>); 7] = [
        // Each asked for light that --visibility off leaves out, in silence.
        (&relight, &["--visibility", "off", "--bounces", "3"], Some(unused("--bounces"))),
        (&render, &["--visibility", "off", "--bounces", "auto"], Some(unused("--bounces"))),
        (
            &delight,
            &["--visibility", "off", "--interreflection", "captured"],
            Some(unused("--interreflection captured")),
        ),
        // Direct light alone, no interreflection, or the pass on, are what they say.
        (&relight, &["--visibility", "off", "--bounces", "0"], None),
        (&delight, &["--visibility", "off", "--interreflection", "off"], None),
        (&relight, &["--bounces", "3"], None),
        (&relight, &["--visibility", "off"], None),
    ];
    for (command, extra, expect) in cases {
        let o = relume(&[command, extra].concat());
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));
        let said =
            stderr(&o).lines().find(|l| l.contains("not used")).map(|l| l.replace("relume: warning: ", ""));
        assert_eq!(said, expect, "{} {extra:?}", command[0]);
    }
}

#[test]
fn bad_render_inputs_are_clear_errors() {
    let (dir, mesh, albedo, sky) = sphere_files("render-bad", [0.5; 3], [1.0; 3]);
    let out = dir.join("never.png");
    let base = ["render", "--mesh", s(&mesh), "--albedo", s(&albedo), "--probe", s(&sky), "-o", s(&out)];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        relume(&a)
    };
    // Each refused before the prefilter and the shadows, so the error is all the run says.
    let early: [(&[&str], &str, &str); 3] = [
        (&["--eye", "0,0,0.1", "--size", "16"], "camera", "inside the mesh"),
        (&["--size", "10000"], "film size", "more than 2^26 pixels"),
        (&["--eye", "1e30,0,0"], "camera", "too far from the target"),
    ];
    for (extra, what, problem) in early {
        let o = with(extra);
        assert_fails(&o, what, problem);
        assert_eq!(stderr(&o).lines().count(), 1, "{extra:?} ran on before failing: {}", stderr(&o));
        assert!(!stderr(&o).contains(s(&mesh)), "{extra:?} blamed the mesh: {}", stderr(&o));
    }
    assert_fails(&with(&["--eye", "0,3,0", "--up", "0,1,0", "--size", "16"]), "camera", "parallel");
    assert_fails(&with(&["--size", "0x16"]), "--size", "expected N or WxH");
    assert_fails(&with(&["--spp", "0"]), "--spp", "expected samples per pixel from 1 to 1024, got 0");
    // 0 meant the default limit in silence.
    assert_fails(
        &with(&["--max-triangles", "0"]),
        "--max-triangles",
        "expected a whole number: 1 or more, got 0",
    );
    assert_fails(&with(&["--tonemap", "filmic"]), "filmic", "possible values");
    assert_fails(
        &with(&["--background", "blue"]),
        "--background",
        "expected probe, black, a grey value, or R,G,B",
    );
    assert_fails(&with(&["--fov", "0"]), "--fov", "field of view must be in (0, 180)");
    // A texture to compare with that has another size than the albedo.
    let small = dir.join("small.exr");
    write(&small, &HdrImage::filled(16, 16, [0.5; 3]));
    assert_fails(&with(&["--texture", s(&small), "--compare", "--size", "16"]), "albedo.exr", "16x16");
    assert!(!out.exists());
    // Relight: an emission of the wrong size.
    let o = relume(&[
        "relight",
        "--mesh",
        s(&mesh),
        "--albedo",
        s(&albedo),
        "--emission",
        s(&small),
        "--probe",
        s(&sky),
        "-o",
        s(&dir.join("relit.exr")),
    ]);
    assert_fails(&o, "small.exr", "16x16");
}

/// The golden scene: Spot under venice_sunset, its texture box-filtered to 32² (so that the
/// texture is magnified on screen, where every filter agrees with a bilinear lookup), from a fixed
/// camera at 128 × 128.
const GOLDEN: &str = "golden/render_spot_venice_128.exr";
const EYE: Vec3 = Vec3::new(1.6, 0.7, 2.2);
const TARGET: Vec3 = Vec3::new(0.0, 0.0, 0.0);
const FOV: f32 = 35.0;
const SIZE: usize = 128;

fn downsample(image: &HdrImage, factor: usize) -> HdrImage {
    let (pixels, w, h) =
        relume_testkit::box_downsample(image.pixels(), image.width(), image.height(), factor);
    HdrImage::new(w, h, pixels).unwrap()
}

/// Bilinear lookup with wrapping, UV (0, 0) at the top-left.
fn bilinear(t: &HdrImage, uv: Vec2) -> [f32; 3] {
    let (w, h) = (t.width() as i64, t.height() as i64);
    let (fx, fy) = (uv.x * w as f32 - 0.5, uv.y * h as f32 - 0.5);
    let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
    let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
    let at = |x: i64, y: i64| t.get(x.rem_euclid(w) as usize, y.rem_euclid(h) as usize);
    let mut out = [0.0; 3];
    for c in 0..3 {
        let top = at(x0, y0)[c] * (1.0 - tx) + at(x0 + 1, y0)[c] * tx;
        let bottom = at(x0, y0 + 1)[c] * (1.0 - tx) + at(x0 + 1, y0 + 1)[c] * tx;
        out[c] = top * (1.0 - ty) + bottom * ty;
    }
    out
}

/// One ray per pixel centre against every triangle; ρ·E/π at the nearest hit, black on a miss.
fn ray_traced(mesh: &Mesh, albedo: &HdrImage, probe: &Probe) -> HdrImage {
    let exact = ExactIrradiance::new(probe, 1).unwrap();
    let forward = (TARGET - EYE).normalize();
    let right = forward.cross(Vec3::Y).normalize();
    let up = right.cross(forward);
    let t = (FOV.to_radians() / 2.0).tan();
    HdrImage::from_fn(SIZE, SIZE, |x, y| {
        let sx = (2.0 * (x as f32 + 0.5) / SIZE as f32 - 1.0) * t;
        let sy = (1.0 - 2.0 * (y as f32 + 0.5) / SIZE as f32) * t;
        let d = (forward + right * sx + up * sy).normalize();
        let mut best: Option<(f32, usize, f32, f32)> = None;
        for (k, tri) in mesh.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize]);
            let (e1, e2) = (b - a, c - a);
            let p = d.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-12 {
                continue;
            }
            let s = EYE - a;
            let u = s.dot(p) / det;
            let q = s.cross(e1);
            let v = d.dot(q) / det;
            let dist = e2.dot(q) / det;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && dist > 0.0 && best.is_none_or(|b| dist < b.0) {
                best = Some((dist, k, u, v));
            }
        }
        let Some((_, k, u, v)) = best else { return [0.0; 3] };
        let tri = mesh.triangles[k];
        let w = [1.0 - u - v, u, v];
        let (mut uv, mut n) = (Vec2::ZERO, Vec3::ZERO);
        for j in 0..3 {
            uv += mesh.uvs[tri[j] as usize] * w[j];
            n += mesh.normals[tri[j] as usize] * w[j];
        }
        let rho = bilinear(albedo, uv);
        let e = exact.eval(Direction::new(n).unwrap_or(Direction::Y));
        [rho[0] * e[0], rho[1] * e[1], rho[2] * e[2]]
    })
}

#[test]
fn spot_matches_the_ray_traced_golden() {
    let (Some(obj), Some(texture), Some(probe_path)) = (
        relume_testkit::shared("meshes/spot/spot_triangulated.obj"),
        relume_testkit::shared("meshes/spot/spot_texture.png"),
        relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr"),
    ) else {
        return;
    };
    let dir = scratch("golden");
    let albedo = downsample(&read(&texture), 32);
    let albedo_path = dir.join("albedo_32.exr");
    write(&albedo_path, &albedo);
    let golden_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests").join(GOLDEN);
    if std::env::var("RELUME_BLESS").is_ok_and(|v| v == "1") {
        let mesh =
            relume_raster::load(&obj, &LoadOptions { normals: NormalSource::Smooth, ..Default::default() })
                .unwrap();
        let probe = Probe::new(read(&probe_path), Mapping::LatLong, Rotation::IDENTITY).unwrap();
        let golden = ray_traced(&mesh, &albedo, &probe);
        io::write_image(
            &golden_path,
            &golden,
            &WriteOptions { pixel_type: io::PixelType::F16, ..Default::default() },
        )
        .unwrap();
        eprintln!("blessed {}", golden_path.display());
    }
    let golden = read(&golden_path);
    let exr = dir.join("view.exr");
    let eye = format!("{},{},{}", EYE.x, EYE.y, EYE.z);
    let o = relume(&[
        "render",
        "--mesh",
        s(&obj),
        "--normals",
        "smooth",
        "--uv-wrap",
        "--albedo",
        s(&albedo_path),
        "--probe",
        s(&probe_path),
        "--eye",
        &eye,
        "--target",
        "0,0,0",
        "--fov",
        "35",
        "--size",
        "128",
        "--spp",
        "1",
        "--background",
        "black",
        // The golden's ray tracer shades without shadows.
        "--visibility",
        "off",
        "-o",
        s(&dir.join("view.png")),
        "--exr",
        s(&exr),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let view = read(&exr);
    // Interior pixels: both paths hit the mesh there and at the four neighbours, so silhouette
    // ties between the fill rule and the ray test do not count.
    let hit = |img: &HdrImage, x: usize, y: usize| img.get(x, y) != [0.0; 3];
    let mut errors = Vec::new();
    let mut edge_mismatch = 0;
    for y in 1..SIZE - 1 {
        for x in 1..SIZE - 1 {
            if hit(&golden, x, y) != hit(&view, x, y) {
                edge_mismatch += 1;
            }
            let around = [(x, y), (x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)];
            if !around.iter().all(|&(a, b)| hit(&golden, a, b) && hit(&view, a, b)) {
                continue;
            }
            let (g, v) = (golden.get(x, y), view.get(x, y));
            for c in 0..3 {
                errors.push(((v[c] - g[c]).abs() / g[c].max(1e-3)) as f64);
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let mean = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    let p99 = errors[errors.len() * 99 / 100];
    eprintln!(
        "Spot vs ray-traced golden: mean {mean:.4}, p99 {p99:.4}, {edge_mismatch} silhouette pixels differ"
    );
    assert!(errors.len() > 3000, "{} values", errors.len());
    // Measured: mean 0.17%, p99 0.43%, no silhouette pixel differs. auto's irradiance is within
    // 1% of exact, and the golden is stored as half floats (0.05%).
    assert!(mean < 0.005, "mean {mean}");
    assert!(p99 < 0.02, "p99 {p99}");
    assert!(edge_mismatch < 40, "{edge_mismatch} silhouette pixels differ");
}
