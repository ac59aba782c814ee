//! The probes in `../shared/data`, written by other tools, against relume's readers and mappings.

use relume_probe::io::{self, ReadOptions};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use relume_testkit::shared;

fn load(rel: &str, mapping: Option<Mapping>) -> Option<Probe> {
    let path = shared(rel)?;
    let mut loaded = io::read_image(&path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    // DWAB's lossy coding leaves tiny negative values; they are not radiance.
    loaded.image.sanitize();
    let mapping = mapping
        .or(loaded.envmap)
        .unwrap_or_else(|| Mapping::detect(loaded.image.width(), loaded.image.height()).unwrap());
    Some(Probe::new(loaded.image, mapping, Rotation::IDENTITY).unwrap())
}

fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-30)
}

/// Mean over valid pixels of |a − b| / (mean of b), per channel averaged: a normalised error that
/// a few dark pixels cannot dominate.
fn normalised_error(a: &HdrImage, b: &HdrImage, keep: impl Fn(usize, usize) -> bool) -> f64 {
    let (mut diff, mut sum, mut n) = (0.0f64, 0.0f64, 0usize);
    for y in 0..a.height() {
        for x in 0..a.width() {
            if !keep(x, y) {
                continue;
            }
            let (p, q) = (a.get(x, y), b.get(x, y));
            for c in 0..3 {
                diff += (p[c] - q[c]).abs() as f64;
                sum += q[c] as f64;
            }
            n += 1;
        }
    }
    assert!(n > 0);
    diff / sum
}

/// A lat-long at 256×128: the area-correct downsample is the "slight blur" of both sides.
fn blurred(p: &Probe) -> Probe {
    p.resample(Mapping::LatLong, 256, 128, Rotation::IDENTITY).unwrap()
}

#[test]
fn kerner_cube_converts_to_kerner_latlong() {
    for (cube, latlong) in
        [("KernerEnvCube.exr", "KernerEnvLatLong.exr"), ("OrientationCube.exr", "OrientationLatLong.exr")]
    {
        let Some(cube) = load(&format!("probes/openexr_kerner/{cube}"), None) else {
            return;
        };
        let Some(ll) = load(&format!("probes/openexr_kerner/{latlong}"), None) else {
            return;
        };
        assert_eq!(cube.mapping(), Mapping::CubeStrip, "the envmap attribute says CUBE");
        assert_eq!(ll.mapping(), Mapping::LatLong);
        let converted = cube.resample(Mapping::LatLong, 1024, 512, Rotation::IDENTITY).unwrap();
        for c in 0..3 {
            let (a, b) = (converted.stats().power[c], ll.stats().power[c]);
            assert!(rel_diff(a, b) < 0.01, "{latlong}: power {a} vs {b}");
        }
        let err = normalised_error(blurred(&converted).image(), blurred(&ll).image(), |_, _| true);
        eprintln!("{latlong}: mean normalised pixel error after blur {:.4}", err);
        // Measured 0.026 for Kerner (a sun of 1657 and half a texel of convention offset), 0.011 for Orientation.
        assert!(err < 0.04, "{latlong}: {err}");
        // A mirrored or turned cube would put the brightest texel elsewhere.
        let (d1, d2) = (converted.stats().brightest_direction, ll.stats().brightest_direction);
        assert!(d1.angle_to(d2) < 0.02, "{d1:?} vs {d2:?}");
    }
}

#[test]
fn kerner_power_matches_the_readme_sh_facts() {
    // ../shared/data/README.md: L00 = 0.5204/0.6737/0.9339 (lat-long), 0.5197/0.6731/0.9334 (cube),
    // and L00 = Y00 ∫L dΩ with Y00 = 1/(2√π).
    let y00 = 0.5 / std::f64::consts::PI.sqrt();
    for (file, l00) in
        [("KernerEnvLatLong.exr", [0.5204, 0.6737, 0.9339]), ("KernerEnvCube.exr", [0.5197, 0.6731, 0.9334])]
    {
        let Some(p) = load(&format!("probes/openexr_kerner/{file}"), None) else {
            return;
        };
        let power = p.stats().power;
        for c in 0..3 {
            assert!(rel_diff(power[c] * y00, l00[c]) < 0.002, "{file}: L00 {} vs {}", power[c] * y00, l00[c]);
        }
    }
}

#[test]
fn mitsuba_mirror_ball_matches_its_source_probe() {
    let Some(ball) = load("probes/mirrorball/venice_sunset_mirrorball.exr", Some(Mapping::MirrorBall)) else {
        return;
    };
    let Some(source) = load("probes/polyhaven_1k/venice_sunset_1k.hdr", None) else {
        return;
    };
    // Ball → lat-long against the source, away from the blind spot around −Z.
    let back = blurred(&ball.resample(Mapping::LatLong, 1024, 512, Rotation::IDENTITY).unwrap());
    let src = blurred(&source);
    let g = *src.geometry();
    let away = |x: usize, y: usize| g.pixel_direction(x, y).is_some_and(|d: Direction| d.z() > -0.5);
    let err = normalised_error(back.image(), src.image(), away);
    eprintln!("mirror ball -> lat-long: normalised error {err:.4} away from -Z");
    assert!(err < 0.03, "{err}");
    // Lat-long → ball against Mitsuba's ball, inside r < 0.95 (the rim is the blind spot).
    let ours = source.resample(Mapping::MirrorBall, 512, 512, Rotation::IDENTITY).unwrap();
    let inside = |x: usize, y: usize| {
        let (a, b) = ((x as f64 + 0.5) / 256.0 - 1.0, 1.0 - (y as f64 + 0.5) / 256.0);
        a * a + b * b < 0.95 * 0.95
    };
    let err = normalised_error(ours.image(), ball.image(), inside);
    eprintln!("lat-long -> mirror ball vs Mitsuba: normalised error {err:.4}");
    assert!(err < 0.02, "{err}");
    // Mitsuba's ball holds the same power as its source, less the blind spot's slivers.
    let (a, b) = (ball.stats().power[1], source.stats().power[1]);
    assert!(rel_diff(a, b) < 0.01, "{a} vs {b}");
}

#[test]
fn every_shared_probe_reads_and_matches_an_independent_decode() {
    let Some(root) = shared("probes") else { return };
    let mut count = 0;
    for dir in std::fs::read_dir(&root).unwrap() {
        for file in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let path = file.unwrap().path();
            let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
            if !matches!(ext, "hdr" | "exr") {
                continue;
            }
            let loaded = io::read_image(&path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"));
            assert!(loaded.image.width() >= 256, "{}", path.display());
            // Poly Haven's .hdr files carry Photoshop's PRIMARIES=0 0 0 0 0 0 0 0, which says
            // nothing: no file here names a colour space other than Rec.709.
            assert!(loaded.chromaticities.is_none_or(|c| c.is_rec709()), "{}", path.display());
            assert!(
                loaded.warnings.iter().all(|w| !w.contains("primaries")),
                "{}: {:?}",
                path.display(),
                loaded.warnings
            );
            count += 1;
            if ext == "hdr" {
                // The `image` crate decodes RGBE at the step's bottom; Radiance and relume at its
                // centre. Means agree within that half step.
                let theirs = image::open(&path).unwrap().into_rgb32f();
                let n = theirs.pixels().len() as f64;
                for c in 0..3 {
                    let m_theirs: f64 = theirs.pixels().map(|p| p.0[c] as f64).sum::<f64>() / n;
                    let m_ours: f64 = loaded.image.pixels().iter().map(|p| p[c] as f64).sum::<f64>() / n;
                    assert!(
                        m_ours >= m_theirs && rel_diff(m_ours, m_theirs) < 0.01,
                        "{}: {m_ours} vs {m_theirs}",
                        path.display()
                    );
                }
            }
        }
    }
    assert!(count >= 14, "found only {count} probes");
}

#[test]
fn dwab_exr_probes_match_their_hdr_originals() {
    // @pmndrs/assets ships downsized Poly Haven probes as B,G,R half DWAB files; the same scenes
    // are in polyhaven_1k as RGBE. Different formats, different decoders, one sky.
    // empty_warehouse differs by 4.5% (measured): the pmndrs copy is a different export.
    for (exr, hdr, tol) in [
        ("bridge", "adams_place_bridge", 0.01),
        ("night", "dikhololo_night", 0.01),
        ("studio", "studio_small_03", 0.01),
        ("warehouse", "empty_warehouse_01", 0.06),
    ] {
        let Some(a) = load(&format!("probes/pmndrs_512/{exr}.exr"), None) else {
            return;
        };
        let Some(b) = load(&format!("probes/polyhaven_1k/{hdr}_1k.hdr"), None) else {
            return;
        };
        assert_eq!(a.image().width(), 512);
        for c in 0..3 {
            let (pa, pb) = (a.stats().power[c], b.stats().power[c]);
            assert!(rel_diff(pa, pb) < tol, "{exr}: power {pa} vs {pb}");
        }
    }
}

#[test]
fn tiled_mipmapped_exr_reads_its_largest_level() {
    let Some(path) = shared("probes/openexr_kerner/KernerEnvLatLong.exr") else {
        return;
    };
    let loaded = io::read_image(&path, &ReadOptions::default()).unwrap();
    assert_eq!((loaded.image.width(), loaded.image.height()), (1024, 512));
}

#[test]
fn the_hdr_decoder_keeps_radiance_s_step_centre_and_round_trips_unbiased() {
    let Some(venice) = relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr") else { return };
    // Radiance decodes (m + ½)·2^(e − 136); image, stb_image and rgbe.c decode m·2^(e − 136).
    let ours = io::read_image(&venice, &Default::default()).unwrap().image;
    let bytes = std::fs::read(&venice).unwrap();
    let theirs = image::load_from_memory_with_format(&bytes, image::ImageFormat::Hdr).unwrap().into_rgb32f();
    let sum = |f: &dyn Fn(usize) -> f64| (0..ours.pixels().len()).map(f).sum::<f64>();
    let ratio = sum(&|i| ours.pixels()[i][1] as f64) / sum(&|i| theirs.as_raw()[3 * i + 1] as f64);
    eprintln!("venice: relume's decode over the image crate's, green: {ratio:.5}");
    // docs/conventions.md: 0.44% brighter on this probe.
    assert!((1.002..1.006).contains(&ratio), "{ratio}");
    // The writer truncates, the reader takes the step's centre: written and read back, values
    // come back unbiased.
    let dir = std::env::temp_dir().join(format!("relume-hdr-bias-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let values = HdrImage::from_fn(256, 128, |x, y| [0.01 + (x * 131 + y * 71) as f32 * 0.0173, 1.0, 3.7]);
    let path = dir.join("values.hdr");
    io::write_image(&path, &values, &Default::default()).unwrap();
    let back = io::read_image(&path, &Default::default()).unwrap().image;
    let bias = (0..values.pixels().len())
        .map(|i| (back.pixels()[i][0] / values.pixels()[i][0] - 1.0) as f64)
        .sum::<f64>()
        / values.pixels().len() as f64;
    assert!(bias.abs() < 3e-4, "mean relative error {bias}");
}
