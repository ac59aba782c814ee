//! Where methods fail: a bright sun, too few samples, black and one-sided probes, extreme values.
//! Each behaviour is measured against exact quadrature and asserted; `docs/stability.md`
//! reports the same numbers.

use relume_prefilter::metrics::{ErrorStats, compare, fibonacci};
use relume_prefilter::{
    ExactIrradiance, HybridParams, Irradiance, McLookup, McParams, McSampling, Method, Remainder, Window,
    auto, build, sh_from_probe,
};
use relume_probe::{Direction, Geometry, HdrImage, Mapping, Probe, Rotation, io};

fn latlong(w: usize, f: impl Fn(Direction) -> [f32; 3]) -> Probe {
    let g = Geometry::new(Mapping::LatLong, w, w / 2).unwrap();
    let img = HdrImage::from_fn(w, w / 2, |x, y| f(g.pixel_direction(x, y).unwrap()));
    Probe::new(img, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

fn error_of(probe: &Probe, method: &Method, normals: &[Direction], reference: &[[f32; 3]]) -> ErrorStats {
    compare(&build(probe, method).unwrap().eval_batch(normals), reference)
}

fn all_methods() -> Vec<Method> {
    let mut m = vec![Method::Exact { level: 0 }, Method::Exact { level: 3 }];
    for order in [1, 2, 8] {
        for window in Window::ALL {
            m.push(Method::Sh { order, window });
        }
    }
    for sampling in [McSampling::Cosine, McSampling::Mis] {
        for lookup in [McLookup::Point, McLookup::Filtered] {
            m.push(Method::Mc(McParams { samples: 32, sampling, lookup, ..McParams::default() }));
        }
    }
    m.push(Method::Hybrid(HybridParams::default()));
    m.push(Method::Hybrid(HybridParams { remainder: Remainder::Exact(2), ..HybridParams::default() }));
    m.push(Method::Table { level: 0, face: 8 });
    m
}

/// A smooth sky of exactly SH order 1 and one texel 10⁵ times brighter than it.
fn single_texel_sun() -> (Probe, Direction) {
    let sun = Direction::new(glam::Vec3::new(0.4, 0.7, -0.3)).unwrap();
    let g = Geometry::new(Mapping::LatLong, 256, 128).unwrap();
    let (sx, sy) = g.pixel_of(sun);
    let mut img = HdrImage::from_fn(256, 128, |x, y| {
        let d = g.pixel_direction(x, y).unwrap();
        [1.0 + 0.5 * d.y(); 3]
    });
    img.set(sx, sy, [1e5; 3]);
    (Probe::new(img, Mapping::LatLong, Rotation::IDENTITY).unwrap(), sun)
}

#[test]
fn a_single_texel_sun_rings_sh_and_hybrid_fixes_it() {
    let (probe, _) = single_texel_sun();
    // Normals whose horizon cuts the sun's texel are left out: there the reference clips the texel
    // whole while the hybrid clips it at sub-texel resolution, and neither is exact.
    let (_, sun) = single_texel_sun();
    let normals: Vec<Direction> = fibonacci(512).into_iter().filter(|n| n.dot(sun).abs() > 0.03).collect();
    let reference = ExactIrradiance::new(&probe, 0).unwrap().eval_batch(&normals);
    let sh2 = error_of(&probe, &Method::Sh { order: 2, window: Window::None }, &normals, &reference);
    let hybrid = error_of(&probe, &Method::Hybrid(HybridParams::default()), &normals, &reference);
    eprintln!("single-texel sun: sh2 rel_max {:.4}, hybrid(sh2) rel_max {:.5}", sh2.rel_max, hybrid.rel_max);
    assert!(sh2.rel_max > 0.2, "order-2 SH cannot follow a point-like sun: {sh2:?}");
    // The sky is exactly order 1 and the sun is integrated exactly: only f32 rounding is left.
    assert!(hybrid.rel_max < 1e-3, "{hybrid:?}");
    // The extracted source is the sun.
    let h = relume_prefilter::HybridIrradiance::new(&probe, &HybridParams::default()).unwrap();
    assert_eq!(h.sources().len(), 1);
}

#[test]
fn point_sampled_monte_carlo_misses_a_small_sun_and_mis_finds_it() {
    let (probe, sun) = single_texel_sun();
    // Normals that see the sun, where missing it matters most.
    let normals: Vec<Direction> = fibonacci(256).into_iter().filter(|n| n.dot(sun) > 0.3).collect();
    let reference = ExactIrradiance::new(&probe, 0).unwrap().eval_batch(&normals);
    let mc = |sampling, lookup| {
        error_of(
            &probe,
            &Method::Mc(McParams { samples: 256, sampling, lookup, ..McParams::default() }),
            &normals,
            &reference,
        )
    };
    let cosine = mc(McSampling::Cosine, McLookup::Point);
    let filtered = mc(McSampling::Cosine, McLookup::Filtered);
    let mis = mc(McSampling::Mis, McLookup::Point);
    eprintln!(
        "sun normals: cosine {:.3}, cosine+filtered {:.3}, mis {:.3}",
        cosine.rel_rms, filtered.rel_rms, mis.rel_rms
    );
    assert!(cosine.rel_rms > 0.3, "{cosine:?}");
    assert!(mis.rel_rms < 0.05, "{mis:?}");
    assert!(filtered.rel_rms < cosine.rel_rms, "filtered lookups spread the sun instead of missing it");
}

/// Least-squares slope of log error against log N.
fn log_slope(ns: &[usize], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = ns.iter().map(|&n| (n as f64).ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let k = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / k, ys.iter().sum::<f64>() / k);
    xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum::<f64>()
        / xs.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>()
}

fn mc_errors(probe: &Probe, sampling: McSampling, ns: &[usize]) -> Vec<f64> {
    let normals = fibonacci(200);
    let reference = ExactIrradiance::new(probe, 0).unwrap().eval_batch(&normals);
    ns.iter()
        .map(|&n| {
            let method = Method::Mc(McParams { samples: n, sampling, ..McParams::default() });
            error_of(probe, &method, &normals, &reference).rel_rms
        })
        .collect()
}

#[test]
fn monte_carlo_error_falls_at_least_as_one_over_root_n() {
    // A smooth probe: stratified samples converge faster than 1/√N, up to 1/N.
    let probe = latlong(256, |d| [1.0 + (4.0 * d.x()).sin() * 0.5 + d.y().max(0.0).powi(4) * 20.0; 3]);
    let ns = [16usize, 64, 256, 1024];
    let errs = mc_errors(&probe, McSampling::Cosine, &ns);
    let slope = log_slope(&ns, &errs);
    eprintln!("smooth probe, MC rel_rms {errs:?}: slope {slope:.3}");
    assert!(errs.windows(2).all(|w| w[1] < w[0]), "{errs:?}");
    assert!((-1.1..=-0.4).contains(&slope), "slope {slope}");
}

#[test]
fn monte_carlo_error_on_the_sun_probe_falls_at_least_as_one_over_root_n() {
    let Some(path) = relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr") else { return };
    let loaded = io::read_image(&path, &Default::default()).unwrap();
    let probe = Probe::new(loaded.image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let probe = probe.resample(Mapping::LatLong, 512, 256, Rotation::IDENTITY).unwrap();
    let ns = [64usize, 256, 1024, 4096];
    let errs = mc_errors(&probe, McSampling::Mis, &ns);
    let slope = log_slope(&ns, &errs);
    eprintln!("venice, MIS rel_rms {errs:?}: slope {slope:.3}");
    // Measured −0.94: MIS takes the sun's variance away and stratification does the rest.
    assert!(errs.windows(2).all(|w| w[1] < w[0]), "{errs:?}");
    assert!((-1.2..=-0.4).contains(&slope), "slope {slope}");
}

#[test]
fn a_black_probe_gives_zero_everywhere_without_nan() {
    let probe = latlong(64, |_| [0.0; 3]);
    let normals = fibonacci(64);
    for method in all_methods() {
        for v in build(&probe, &method).unwrap().eval_batch(&normals) {
            assert_eq!(v, [0.0; 3], "{}", method.label());
        }
    }
    let stats = compare(&[[0.0; 3]; 4], &[[0.0; 3]; 4]);
    assert_eq!((stats.rel_max, stats.norm_max, stats.counted), (0.0, 0.0, 0));
}

#[test]
fn a_value_that_is_not_a_number_is_an_infinite_error_and_not_none() {
    // A probe with inf in it gives NaN (0 · inf) to every method and to the reference alike;
    // an error of 0 would pass it as exact.
    let (one, nan) = ([1.0f32; 3], [f32::NAN; 3]);
    for (values, reference) in [([one, nan], [one, one]), ([one, one], [one, nan]), ([nan, nan], [nan, nan])]
    {
        let stats = compare(&values, &reference);
        assert!(
            stats.norm_max == f64::INFINITY && stats.norm_rms == f64::INFINITY,
            "{values:?} {reference:?}"
        );
    }
    let stats = compare(&[one, nan], &[one, one]);
    assert_eq!((stats.rel_max, stats.rel_rms), (f64::INFINITY, f64::INFINITY));
}

#[test]
fn light_from_above_leaves_downward_normals_dark_and_excluded_by_definition() {
    let probe = latlong(512, |d| [if d.y() > 0.0 { 1.0 } else { 0.0 }; 3]);
    let exact = ExactIrradiance::new(&probe, 0).unwrap();
    assert!(exact.eval(Direction::NEG_Y)[0].abs() < 1e-6);
    assert!((exact.eval(Direction::Y)[0] - 1.0).abs() < 1e-4);
    let normals = fibonacci(400);
    let reference = exact.eval_batch(&normals);
    let sh2 = error_of(&probe, &Method::Sh { order: 2, window: Window::None }, &normals, &reference);
    // E/π = (1 + cos θ)/2 from +Y; under 5% of its mean (½) where cos θ < −0.95: 2.5% of the
    // sphere, left out of the relative error.
    assert!(sh2.excluded >= 5 && sh2.excluded <= 15, "{sh2:?}");
    assert_eq!(sh2.counted + sh2.excluded, 400);
    // The normalised error still sees them, and stays finite.
    assert!(sh2.norm_max.is_finite() && sh2.norm_max > 0.0);
}

#[test]
fn tiny_and_extreme_probes_give_finite_non_negative_irradiance() {
    let one = Probe::new(HdrImage::filled(1, 1, [2.0; 3]), Mapping::MirrorBall, Rotation::IDENTITY).unwrap();
    let two = Probe::new(HdrImage::filled(2, 1, [2.0; 3]), Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let extreme = latlong(64, |d| {
        let t = ((d.x() * 7.0).sin() * 0.5 + 0.5) * 60.0 - 30.0;
        [10f32.powf(t), 1e30, 1e-30]
    });
    let mut single = HdrImage::filled(64, 32, [0.0; 3]);
    single.set(10, 10, [1.0, 0.0, 1e-30]);
    let single = Probe::new(single, Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let normals = fibonacci(64);
    for (name, probe) in
        [("1x1 ball", &one), ("2x1 lat-long", &two), ("1e-30..1e30", &extreme), ("one texel", &single)]
    {
        for method in all_methods() {
            let Ok(e) = build(probe, &method) else { continue };
            for v in e.eval_batch(&normals) {
                assert!(v.iter().all(|c| c.is_finite() && *c >= 0.0), "{name}, {}: {v:?}", method.label());
            }
        }
    }
    // The 2×1 lat-long is still a constant probe. Its order-2 SH projection is exact; the exact
    // sum is not, because each of its two texels spans a hemisphere (docs/methods.md).
    let e = build(&two, &Method::Sh { order: 2, window: Window::None }).unwrap().eval(Direction::Y);
    assert!((e[0] - 2.0).abs() < 1e-5, "{e:?}");
}

#[test]
fn the_sun_probe_rings_order_two_sh_and_hybrid_stays_within_tolerance() {
    let Some(path) = relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr") else { return };
    let loaded = io::read_image(&path, &Default::default()).unwrap();
    let probe = Probe::new(loaded.image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let normals = fibonacci(256);
    let exact = ExactIrradiance::new(&probe, 1).unwrap();
    let reference = exact.eval_batch(&normals);
    let tolerance = 0.01;
    let sh2 = error_of(&probe, &Method::Sh { order: 2, window: Window::None }, &normals, &reference);
    assert!(sh2.rel_max > tolerance, "{sh2:?}");
    // Ringing: the truncated series undershoots the darkest exact irradiance.
    let dirs = fibonacci(4096);
    let exact_min = exact
        .eval_batch(&dirs)
        .iter()
        .map(|e| relume_probe::luminance(*e) as f64)
        .fold(f64::INFINITY, f64::min);
    let neg = sh_from_probe(&probe, 2, Window::None).unwrap().negativity(&dirs).unwrap();
    assert!(neg.min < 0.95 * exact_min, "sh2 min {} vs exact {exact_min}", neg.min);
    let hybrid = error_of(
        &probe,
        &Method::Hybrid(HybridParams { remainder: Remainder::Exact(4), ..HybridParams::default() }),
        &normals,
        &reference,
    );
    assert!(hybrid.rel_max < tolerance, "{hybrid:?}");
    let hybrid_sh2 = error_of(&probe, &Method::Hybrid(HybridParams::default()), &normals, &reference);
    assert!(hybrid_sh2.rel_max < sh2.rel_max, "{hybrid_sh2:?} vs {sh2:?}");
    let choice = auto::choose(&probe, tolerance, &normals, 64 * 32).unwrap();
    assert!(choice.meets_tolerance && choice.chosen.error.rel_max <= tolerance);
    // Checked independently: other directions, against exact quadrature at full resolution.
    let others = fibonacci(301);
    let truth = ExactIrradiance::new(&probe, 0).unwrap().eval_batch(&others);
    let held_out = compare(&choice.irradiance.eval_batch(&others), &truth);
    eprintln!("auto's choice on held-out directions: rel_max {:.4}", held_out.rel_max);
    assert!(held_out.rel_max <= 1.5 * tolerance, "{held_out:?}");
    eprintln!(
        "venice: sh2 {:.4}, hybrid(sh2) {:.4}, hybrid(exact4) {:.4}, auto {}",
        sh2.rel_max,
        hybrid_sh2.rel_max,
        hybrid.rel_max,
        choice.chosen.method.label()
    );
}

#[test]
fn kerner_latlong_and_cube_give_the_same_irradiance() {
    let load = |name: &str| -> Option<Probe> {
        let path = relume_testkit::shared(&format!("probes/openexr_kerner/{name}"))?;
        let loaded = io::read_image(&path, &Default::default()).unwrap();
        let mapping = loaded.envmap.unwrap();
        Some(Probe::new(loaded.image, mapping, Rotation::IDENTITY).unwrap())
    };
    let (Some(ll), Some(cube)) = (load("KernerEnvLatLong.exr"), load("KernerEnvCube.exr")) else { return };
    let normals = fibonacci(256);
    let a = ExactIrradiance::new(&ll, 1).unwrap().eval_batch(&normals);
    let b = ExactIrradiance::new(&cube, 1).unwrap().eval_batch(&normals);
    let e = compare(&b, &a);
    eprintln!("Kerner cube vs lat-long irradiance: rel_max {:.4}", e.rel_max);
    assert!(e.rel_max < 0.01, "{e:?}");
    let sh_ll = build(&ll, &Method::Sh { order: 2, window: Window::None }).unwrap().eval_batch(&normals);
    let sh_cube = build(&cube, &Method::Sh { order: 2, window: Window::None }).unwrap().eval_batch(&normals);
    assert!(compare(&sh_cube, &sh_ll).rel_max < 0.01);
}

#[test]
fn sources_on_the_image_border_are_extracted() {
    // A sun at the zenith sits in the top row; one at u = 0 straddles the lat-long seam.
    for sun in [Direction::Y, Direction::NEG_Z, Direction::NEG_Y] {
        let g = Geometry::new(Mapping::LatLong, 128, 64).unwrap();
        let (sx, sy) = g.pixel_of(sun);
        let mut img = HdrImage::filled(128, 64, [1.0; 3]);
        for dx in [0usize, 127] {
            img.set((sx + dx) % 128, sy, [1e4; 3]);
        }
        let probe = Probe::new(img, Mapping::LatLong, Rotation::IDENTITY).unwrap();
        let h = relume_prefilter::HybridIrradiance::new(&probe, &HybridParams::default()).unwrap();
        assert_eq!(h.sources().len(), 1, "{sun:?}: one source across the seam");
        assert!(h.sources()[0].direction.angle_to(sun) < 0.1);
    }
}

#[test]
fn a_source_just_over_the_threshold_is_found_whole_and_one_just_under_is_not() {
    // A white sky of 1 with two 3 × 3 patches: 25 and 19, either side of the cut, which is 20
    // times the solid-angle-weighted mean (1.002 here). The split searches only rows whose
    // brightest pixel passes the cut, so a faint source tests that search; it measures the rows
    // itself, or takes them from cells read at any level.
    for (mapping, w, h) in [(Mapping::LatLong, 256, 128), (Mapping::MirrorBall, 128, 128)] {
        let mut img = HdrImage::filled(w, h, [1.0; 3]);
        for (x0, y0, l) in [(40, 60, 25.0), (80, 50, 19.0)] {
            for (dx, dy) in (0..3).flat_map(|dy| (0..3).map(move |dx| (dx, dy))) {
                img.set(x0 + dx, y0 + dy, [l; 3]);
            }
        }
        let probe = Probe::new(img, mapping, Rotation::IDENTITY).unwrap();
        let cells = |level| relume_prefilter::samples::Cells::from_probe(&probe, level).unwrap();
        let params = HybridParams::default();
        let splits = [
            relume_prefilter::split(&probe, &params).unwrap(),
            relume_prefilter::split_lit(&probe, &params, cells(0).light()).unwrap(),
            relume_prefilter::split_lit(&probe, &params, cells(2).light()).unwrap(),
        ];
        for split in splits {
            assert_eq!(split.info.len(), 1, "{mapping:?}: {:?}", split.info);
            assert_eq!(split.info[0].pixels, 9, "{mapping:?}");
            // The ring around the patch is the sky: each pixel keeps 1 and gives up 24.
            assert_eq!(split.changes.len(), 9, "{mapping:?}");
            assert!(split.changes.iter().all(|&(i, left)| (60..63).contains(&(i / w)) && left == [1.0; 3]));
        }
    }
}

#[test]
fn the_reference_refuses_cells_at_another_level() {
    let probe = latlong(512, |_| [1.0; 3]);
    let cells = relume_prefilter::samples::Cells::from_probe(&probe, 3).unwrap();
    assert_eq!(auto::reference_level(&probe), 1);
    let e = auto::reference_from_cells(&probe, &cells).err().expect("level 3 cells for a level 1 reference");
    assert_eq!(e.kind(), relume_probe::ErrorKind::InvalidParameter, "{e}");
}

/// A lossy DCT codec's ringing beside a sun, as DWAB leaves it (−3400 beside a 22,000 sun in
/// the shared pmndrs probes): in the sun's 8 × 8 block, a checkerboard that decays within two
/// pixels of the sun, from ±15% of it, with no DC term — DCT quantisation keeps block means.
/// Irradiance is a low-pass filter: summed raw, the ringing integrates out; clamped at zero, its
/// negative half comes back as light. This is why `--negatives keep` is the default.
#[test]
fn ringing_beside_a_sun_integrates_out_from_raw_pixels_and_not_once_clamped() {
    let (w, h) = (256, 128);
    let (sun, block) = ((82usize, 42usize), (80usize, 40usize));
    let original = HdrImage::from_fn(w, h, |x, y| {
        let on_sun = (sun.0..sun.0 + 2).contains(&x) && (sun.1..sun.1 + 2).contains(&y);
        [if on_sun { 20_000.0 } else { 1.0 }; 3]
    });
    let g = Geometry::new(Mapping::LatLong, w, h).unwrap();
    let cells: Vec<(usize, usize)> =
        (block.1..block.1 + 8).flat_map(|y| (block.0..block.0 + 8).map(move |x| (x, y))).collect();
    let pattern = |&(x, y): &(usize, usize)| {
        let r2 = (x as f64 - sun.0 as f64 - 0.5).powi(2) + (y as f64 - sun.1 as f64 - 0.5).powi(2);
        let sign = if (x + y) % 2 == 0 { 1.0 } else { -1.0 };
        sign * 3000.0 * (-r2 / 4.0).exp()
    };
    // Take out the block's solid-angle-weighted mean: the DC term a DCT codec keeps.
    let omega: f64 = cells.iter().map(|&(x, y)| g.solid_angle(x, y)).sum();
    let dc = cells.iter().map(|c| pattern(c) * g.solid_angle(c.0, c.1)).sum::<f64>() / omega;
    let mut ringing = original.clone();
    for c in &cells {
        let p = ringing.get(c.0, c.1);
        ringing.set(c.0, c.1, p.map(|v| v + (pattern(c) - dc) as f32));
    }
    let mut clamped = ringing.clone();
    assert!(clamped.clamp_negative() > 3 * 20, "the ringing goes below zero");
    let normals = fibonacci(512);
    let e = |img: &HdrImage| {
        let probe = Probe::new(img.clone(), Mapping::LatLong, Rotation::IDENTITY).unwrap();
        ExactIrradiance::new(&probe, 0).unwrap().eval_batch(&normals)
    };
    let truth = e(&original);
    let (raw, zeroed) = (compare(&e(&ringing), &truth), compare(&e(&clamped), &truth));
    eprintln!(
        "ringing: raw max {:.4}, clamped max {:.4} against the ringing-free probe",
        raw.rel_max, zeroed.rel_max
    );
    // Measured 0.3% raw and 15% clamped with a centre-rule sum in numpy.
    assert!(raw.rel_max < 0.01, "raw: {raw:?}");
    assert!(zeroed.rel_max > 0.05, "clamped: {zeroed:?}");
}

#[test]
fn the_reference_of_a_large_probe_keeps_its_blocks_angular_size_and_its_accuracy() {
    // A 2048 × 1024 sky with a 0.5° sun: the reference averages 8 × 8 blocks (level 3), the
    // angular size of a 1k probe's 4 × 4, and keeps the sun exact.
    let sun = Direction::new(glam::Vec3::new(0.3, 0.5, 0.8)).unwrap();
    let probe = latlong(2048, |d| {
        let sky = 0.4 + 0.6 * d.y().max(0.0);
        let s = if d.angle_to(sun) < 0.5f32.to_radians() { 4000.0 } else { 0.0 };
        [sky + s, sky + 0.9 * s, 1.2 * sky + 0.8 * s]
    });
    assert_eq!(auto::reference_level(&probe), 3);
    assert_eq!(auto::reference_level(&latlong(1024, |_| [1.0; 3])), 2);
    let normals = fibonacci(512);
    let truth = ExactIrradiance::new(&probe, 0).unwrap().eval_batch(&normals);
    let e = compare(&auto::reference(&probe).unwrap().eval_batch(&normals), &truth);
    eprintln!("the 2k reference against every pixel: {:.5} max, {:.5} rms", e.rel_max, e.rel_rms);
    // The 1k references measure 0.02% (Venice) and 0.06% (kiara_1_dawn) against every pixel.
    assert!(e.rel_max < 1e-3, "{e:?}");
}

#[test]
fn exact_quadrature_gives_the_same_bits_for_a_normal_alone_and_in_a_block() {
    // Blocks of normals share each bucket's reads; every normal is still summed in its own order.
    let sun = Direction::new(glam::Vec3::new(-0.2, 0.3, 0.9)).unwrap();
    let probe = latlong(256, |d| {
        let s = if d.angle_to(sun) < 0.05 { 500.0 } else { 0.0 };
        [0.2 + d.x().abs() + s, 0.3 + 0.5 * d.y().max(0.0) + s, 0.1 + s]
    });
    let exact = ExactIrradiance::new(&probe, 0).unwrap();
    let normals = fibonacci(203);
    let alone: Vec<[f32; 3]> = normals.iter().map(|n| exact.eval(*n)).collect();
    assert_eq!(exact.eval_batch(&normals), alone);
}
