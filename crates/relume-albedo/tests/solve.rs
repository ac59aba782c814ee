//! The solver against closed forms and forward renders by an independent code path: exact
//! quadrature at level 0 evaluated here, per texel, with the albedo known in advance.

use glam::{Vec2, Vec3};
use relume_albedo::{
    AboveOne, Calibration, Captured, ErrorKind, Fill, Indirect, KeepIrradiance, Solution, SolveOptions,
    TexelStatus, classify, dilate_gutter, fill, push_pull, solve,
};
use relume_prefilter::{Method, Window, auto, build};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use relume_raster::{Mesh, RasterOptions, UvRaster, rasterize, uv_sphere};

const W: usize = 128;
const H: usize = 64;

/// A sky with a warm sun and a dim ground: smooth except for the sun.
fn sky(sun_gain: f32) -> Probe {
    let g = relume_probe::Geometry::new(Mapping::LatLong, 128, 64).unwrap();
    let sun = Direction::new(Vec3::new(0.4, 0.7, 0.6)).unwrap();
    let image = HdrImage::from_fn(128, 64, |x, y| {
        let d = g.pixel_direction(x, y).unwrap();
        let base = if d.y() > 0.0 { [0.5, 0.7, 1.0] } else { [0.3, 0.25, 0.2] };
        let s = if d.angle_to(sun) < 0.06 { sun_gain } else { 0.0 };
        [base[0] + s, base[1] + 0.9 * s, base[2] + 0.7 * s]
    });
    Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

/// A known albedo in [0.05, 0.95]: stripes in u, a ramp in v, different per channel.
fn true_albedo(x: usize, y: usize) -> [f32; 3] {
    let (u, v) = ((x as f32 + 0.5) / W as f32, (y as f32 + 0.5) / H as f32);
    let stripe = if ((u * 8.0) as usize).is_multiple_of(2) { 0.8 } else { 0.3 };
    [stripe, 0.05 + 0.9 * v, 0.5 + 0.4 * (u * 6.0).sin()]
}

fn sphere_raster() -> UvRaster {
    rasterize(&uv_sphere(48, 96), &RasterOptions { gutter: 0, ..RasterOptions::new(W, H) }).unwrap()
}

/// L = ρ · E/π per texel, by the test kit's brute force over every probe pixel (no relume code).
fn forward(raster: &UvRaster, probe: &Probe, albedo: impl Fn(usize, usize) -> [f32; 3]) -> HdrImage {
    let (w, h) = (raster.width, raster.height);
    let rho: Vec<[f32; 3]> = (0..w * h).map(|i| albedo(i % w, i / w)).collect();
    let normals: Vec<Option<[f32; 3]>> = (0..w * h)
        .map(|i| {
            let covered = raster.is_covered(i);
            Direction::new(Vec3::from(raster.normal[i])).filter(|_| covered).map(|n| n.vec().to_array())
        })
        .collect();
    let image = probe.image();
    let lit =
        relume_testkit::brute_force::forward(&rho, &normals, (image.pixels(), image.width(), image.height()));
    HdrImage::new(w, h, lit).unwrap()
}

fn captured(radiance: &HdrImage) -> Captured<'_> {
    Captured { radiance, emission: None, clipped: None }
}

/// Max and mean relative error of the valid texels against the true albedo.
fn albedo_error(solution: &Solution, truth: impl Fn(usize, usize) -> [f32; 3]) -> (f32, f32) {
    let (mut max, mut sum, mut n) = (0.0f32, 0.0f32, 0);
    for (i, s) in solution.status.iter().enumerate() {
        if *s != TexelStatus::Valid {
            continue;
        }
        let (a, t) = (solution.albedo.pixels()[i], truth(i % W, i / W));
        for c in 0..3 {
            let e = (a[c] - t[c]).abs() / t[c];
            max = max.max(e);
            sum += e;
            n += 1;
        }
    }
    (max, sum / n.max(1) as f32)
}

fn mesh_normals(raster: &UvRaster) -> Vec<Direction> {
    raster.normal.iter().step_by(7).filter_map(|n| Direction::new(Vec3::from(*n))).collect()
}

#[test]
fn auto_at_one_percent_recovers_a_known_albedo_within_the_tolerance() {
    let probe = sky(300.0);
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, true_albedo);
    let normals = mesh_normals(&raster);
    let choice = auto::choose(&probe, 0.01, &normals, normals.len()).unwrap();
    let solution = solve(
        raster.clone(),
        &captured(&radiance),
        choice.irradiance.as_ref(),
        &probe,
        &SolveOptions::default(),
    )
    .unwrap();
    let (max, mean) = albedo_error(&solution, true_albedo);
    eprintln!("auto chose {}: albedo error max {max:.4}, mean {mean:.5}", choice.chosen.method.label());
    assert!(solution.counts.valid > solution.counts.covered * 9 / 10);
    // The tolerance bounds E's error on the validation normals; all texels get a little slack.
    assert!(max < 0.015 && mean < 0.004, "max {max}, mean {mean}");
}

#[test]
fn order_two_sh_is_exact_enough_for_a_smooth_probe() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, true_albedo);
    let sh = build(&probe, &Method::Sh { order: 2, window: Window::None }).unwrap();
    let solution =
        solve(raster.clone(), &captured(&radiance), sh.as_ref(), &probe, &SolveOptions::default()).unwrap();
    let (max, _) = albedo_error(&solution, true_albedo);
    // Order 2 captures a clamped cosine's convolution to within 3% for any probe (Ramamoorthi and
    // Hanrahan 2001), and far better for a two-tone sky.
    assert!(max < 0.03, "max {max}");
}

/// The irradiance kept beside the albedo is the brute-force renderer's E/π (its radiance over
/// the true albedo), and by default none is kept: the albedo is solved where E/π was written.
#[test]
fn the_kept_irradiance_is_the_forward_renderers() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, true_albedo);
    let exact = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let keep = SolveOptions { irradiance: KeepIrradiance::Keep, ..Default::default() };
    let kept = solve(raster.clone(), &captured(&radiance), exact.as_ref(), &probe, &keep).unwrap();
    let e = kept.irradiance.as_ref().unwrap();
    let mut checked = 0;
    for (i, status) in kept.status.iter().enumerate() {
        if *status == TexelStatus::Valid {
            let (x, y) = (i % W, i / W);
            let expect = radiance.get(x, y)[1] / true_albedo(x, y)[1];
            assert!((e[i][1] - expect).abs() <= 2e-3 * expect, "texel {i}: {} vs {expect}", e[i][1]);
            checked += 1;
        }
    }
    assert!(checked > 1000, "{checked}");
    let discarded =
        solve(raster.clone(), &captured(&radiance), exact.as_ref(), &probe, &SolveOptions::default())
            .unwrap();
    assert!(discarded.irradiance.is_none());
    assert_eq!(discarded.albedo.pixels(), kept.albedo.pixels());
}

/// Light from above only: the bottom of the sphere gets no irradiance at all.
fn overhead() -> Probe {
    let g = relume_probe::Geometry::new(Mapping::LatLong, 64, 32).unwrap();
    let image = HdrImage::from_fn(64, 32, |x, y| {
        if g.pixel_direction(x, y).unwrap().y() > 0.3 { [1.0; 3] } else { [0.0; 3] }
    });
    Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

#[test]
fn normals_facing_away_from_all_light_are_invalid_never_divided_and_filled() {
    let probe = overhead();
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, |_, _| [0.6; 3]);
    let exact = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let mut solution =
        solve(raster.clone(), &captured(&radiance), exact.as_ref(), &probe, &SolveOptions::default())
            .unwrap();
    let below = solution.counts.below_floor;
    assert!(below > 1000, "{below} texels below the floor");
    for (i, s) in solution.status.iter().enumerate() {
        let n = raster.normal[i];
        if *s == TexelStatus::BelowFloor {
            // Below the horizon of every lit direction: n·l ≤ 0 for all l with l_y > 0.3.
            assert!(n[1] < -0.2, "texel {i} with normal {n:?}");
            assert_eq!(solution.confidence[i], 0.0);
            assert_eq!(solution.albedo.pixels()[i], [0.0; 3]);
        }
        if *s == TexelStatus::Valid {
            assert!(solution.albedo.pixels()[i].iter().all(|v| v.is_finite() && (*v - 0.6).abs() < 1e-3));
        }
    }
    // Filling averages valid texels, so a constant albedo comes back within their 1e-3.
    fill(&mut solution, Fill::PushPull);
    assert_eq!(solution.counts.filled, below);
    for (i, s) in solution.status.iter().enumerate() {
        if *s == TexelStatus::BelowFloor {
            let a = solution.albedo.pixels()[i];
            assert!(a.iter().all(|v| (*v - 0.6).abs() < 1e-3), "filled {a:?}");
            assert_eq!(solution.confidence[i], 0.0);
        }
    }
}

#[test]
fn a_higher_floor_invalidates_more_texels() {
    let probe = overhead();
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, |_, _| [0.6; 3]);
    let exact = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let at = |floor| {
        solve(
            raster.clone(),
            &captured(&radiance),
            exact.as_ref(),
            &probe,
            &SolveOptions { floor, ..Default::default() },
        )
        .unwrap()
        .counts
        .below_floor
    };
    assert!(at(0.2) > at(0.01));
    assert!(
        solve(
            raster.clone(),
            &captured(&radiance),
            exact.as_ref(),
            &probe,
            &SolveOptions { floor: f32::NAN, ..Default::default() }
        )
        .is_err()
    );
}

#[test]
fn clipped_texels_are_invalid_and_filled_from_their_neighbours() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, |_, _| [0.4; 3]);
    let clipped: Vec<bool> = (0..W * H).map(|i| (i % W) / 8 == 5 && raster.is_covered(i)).collect();
    let sh = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let c = Captured { radiance: &radiance, emission: None, clipped: Some(&clipped) };
    let mut solution = solve(raster.clone(), &c, sh.as_ref(), &probe, &SolveOptions::default()).unwrap();
    let n = clipped.iter().filter(|c| **c).count();
    assert_eq!(solution.counts.clipped, n);
    fill(&mut solution, Fill::PushPull);
    for i in (0..W * H).filter(|i| clipped[*i]) {
        assert_eq!(solution.status[i], TexelStatus::Clipped);
        assert_eq!(solution.confidence[i], 0.0);
        assert!(solution.albedo.pixels()[i].iter().all(|v| (*v - 0.4).abs() < 1e-3));
    }
    // Without the fill they stay black.
    let mut black = solve(raster.clone(), &c, sh.as_ref(), &probe, &SolveOptions::default()).unwrap();
    fill(&mut black, Fill::Black);
    assert!(clipped.iter().zip(black.albedo.pixels()).all(|(c, a)| !c || *a == [0.0; 3]));
}

#[test]
fn push_pull_interpolates_between_known_values() {
    // Known on the left and right columns only: every filled value lies between them.
    let (w, h) = (33, 9);
    let values: Vec<[f32; 3]> = (0..w * h).map(|i| if i % w == 0 { [0.0; 3] } else { [1.0; 3] }).collect();
    let known: Vec<bool> = (0..w * h).map(|i| i % w == 0 || i % w == w - 1).collect();
    let out = push_pull(&values, &known, w, h).unwrap();
    for (i, v) in out.iter().enumerate() {
        assert!((0.0..=1.0).contains(&v[0]), "{i}: {v:?}");
        if known[i] {
            assert_eq!(*v, values[i]);
        }
    }
    // Monotone across the row, on the whole.
    assert!(out[4 * w + 4][0] < out[4 * w + 28][0]);
    assert!(push_pull(&values, &vec![false; w * h], w, h).is_none());
}

#[test]
fn a_wrong_exposure_is_flagged_above_one_and_clamped_only_when_asked() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, |_, _| [0.9; 3]);
    let mut bright = radiance.clone();
    bright.scale([2.0; 3]);
    let e = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let flagged =
        solve(raster.clone(), &captured(&bright), e.as_ref(), &probe, &SolveOptions::default()).unwrap();
    assert_eq!(flagged.counts.albedo_above_one, flagged.counts.valid);
    assert!((flagged.stats.mean[0] - 1.8).abs() < 2e-3);
    let clamped = solve(
        raster.clone(),
        &captured(&bright),
        e.as_ref(),
        &probe,
        &SolveOptions { above_one: AboveOne::Clamp, ..Default::default() },
    )
    .unwrap();
    assert_eq!(clamped.counts.albedo_above_one, flagged.counts.valid);
    assert!(clamped.albedo.pixels().iter().all(|a| a.iter().all(|v| *v <= 1.0)));
}

#[test]
fn calibration_against_a_grey_card_recovers_an_unknown_exposure() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    // The left third is a grey card of 0.18; the capture is 0.37× too dark.
    let truth = |x: usize, y: usize| if x < W / 3 { [0.18; 3] } else { true_albedo(x, y) };
    let mut radiance = forward(&raster, &probe, truth);
    radiance.scale([0.37; 3]);
    let mask: Vec<bool> = (0..W * H).map(|i| i % W < W / 3).collect();
    let e = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let options =
        SolveOptions { calibration: Some(Calibration { value: 0.18, mask: &mask }), ..Default::default() };
    let solution = solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &options).unwrap();
    assert!((solution.scale - 1.0 / 0.37).abs() < 1e-3 * solution.scale, "scale {}", solution.scale);
    let (max, _) = albedo_error(&solution, truth);
    assert!(max < 1e-3, "{max}");
    // A mask of the wrong size, or one over no valid texel, is an error.
    let short = vec![true; 10];
    let bad =
        SolveOptions { calibration: Some(Calibration { value: 0.18, mask: &short }), ..Default::default() };
    assert!(solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &bad).is_err());
    let none = vec![false; W * H];
    let bad =
        SolveOptions { calibration: Some(Calibration { value: 0.18, mask: &none }), ..Default::default() };
    assert!(solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &bad).is_err());
}

#[test]
fn indirect_light_in_the_captures_units_is_calibrated_with_it_and_its_untrusted_share_lowers_confidence() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    let truth = |x: usize, y: usize| if x < W / 3 { [0.18; 3] } else { true_albedo(x, y) };
    // The mesh's own light on each texel, E_ind/π: any positive field, here a ramp in u.
    let thrown: Vec<[f32; 3]> = (0..W * H).map(|i| [0.1 + 0.4 * (i % W) as f32 / W as f32; 3]).collect();
    let direct = forward(&raster, &probe, truth);
    let gain = 0.37;
    let radiance = HdrImage::from_fn(W, H, |x, y| {
        let (i, rho) = (y * W + x, truth(x, y));
        [0, 1, 2].map(|c| gain * (direct.get(x, y)[c] + rho[c] * thrown[i][c]))
    });
    // Gathered from the capture, the indirect light carries the capture's unknown gain too.
    let light: Vec<[f32; 3]> = thrown.iter().map(|v| v.map(|x| x * gain)).collect();
    let mask: Vec<bool> = (0..W * H).map(|i| i % W < W / 3).collect();
    let e = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let solve_with = |untrusted: &[f32]| {
        let options = SolveOptions {
            calibration: Some(Calibration { value: 0.18, mask: &mask }),
            indirect: Some(Indirect { light: &light, untrusted }),
            irradiance: KeepIrradiance::Keep,
            ..Default::default()
        };
        solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &options).unwrap()
    };
    let trusted = solve_with(&vec![0.0; W * H]);
    assert!((trusted.scale - 1.0 / gain).abs() < 1e-3 * trusted.scale, "scale {}", trusted.scale);
    let (max, _) = albedo_error(&trusted, truth);
    assert!(max < 2e-3, "{max}");
    // Half of every texel's indirect light read from untrusted texels: confidence drops by half
    // the indirect share of its light.
    let half = solve_with(&vec![0.5; W * H]);
    let mut checked = 0;
    for i in 0..W * H {
        if trusted.status[i] != TexelStatus::Valid || trusted.confidence[i] == 0.0 {
            continue;
        }
        let share = thrown[i][1] / relume_probe::luminance(trusted.irradiance.as_ref().unwrap()[i]);
        let expect = trusted.confidence[i] * (1.0 - 0.5 * share);
        assert!((half.confidence[i] - expect).abs() < 1e-3, "texel {i}: {} vs {expect}", half.confidence[i]);
        checked += 1;
    }
    assert!(checked > 1000, "{checked}");
}

#[test]
fn emission_is_subtracted_and_negative_radiance_counted() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    let radiance = forward(&raster, &probe, |_, _| [0.5; 3]);
    let mut glowing = radiance.clone();
    for p in glowing.pixels_mut() {
        *p = p.map(|v| v + 0.25);
    }
    let emission = HdrImage::filled(W, H, [0.25; 3]);
    let e = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let c = Captured { radiance: &glowing, emission: Some(&emission), clipped: None };
    let solution = solve(raster.clone(), &c, e.as_ref(), &probe, &SolveOptions::default()).unwrap();
    assert!((solution.stats.mean[1] - 0.5).abs() < 1e-3);
    assert_eq!(solution.counts.negative_radiance, 0);
    let too_much = HdrImage::filled(W, H, [100.0; 3]);
    let c = Captured { radiance: &glowing, emission: Some(&too_much), clipped: None };
    let solution = solve(raster.clone(), &c, e.as_ref(), &probe, &SolveOptions::default()).unwrap();
    assert_eq!(solution.counts.negative_radiance, 3 * solution.counts.valid);
    assert_eq!(solution.stats.mean, [0.0; 3]);
}

#[test]
fn overlapping_uv_islands_are_counted_and_trusted_less() {
    // Two quads facing +Z and −Z, both mapped onto the whole texture.
    let quad = |z: f32, n: f32| {
        let p = [
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(1.0, -1.0, z),
            Vec3::new(1.0, 1.0, z),
            Vec3::new(-1.0, 1.0, z),
        ];
        (p, Vec3::new(0.0, 0.0, n))
    };
    let mut mesh = Mesh::default();
    for (k, (p, n)) in [quad(0.0, 1.0), quad(0.0, -1.0)].into_iter().enumerate() {
        mesh.positions.extend(p);
        mesh.normals.extend([n; 4]);
        mesh.uvs.extend([Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)]);
        let b = 4 * k as u32;
        mesh.triangles.extend([[b, b + 1, b + 2], [b, b + 2, b + 3]]);
    }
    let raster = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(16, 16) }).unwrap();
    let probe = sky(0.0);
    let radiance = HdrImage::filled(16, 16, [0.3; 3]);
    let e = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let solution =
        solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &SolveOptions::default()).unwrap();
    assert_eq!(solution.counts.overlapping, 256);
    assert!(solution.confidence.iter().all(|c| *c <= 0.5));
}

#[test]
fn a_mirror_ball_probe_gives_the_same_albedo_where_its_rim_does_not_light_the_texel() {
    let latlong = sky(0.0);
    let ball = latlong.resample(Mapping::MirrorBall, 256, 256, Rotation::IDENTITY).unwrap();
    let raster = sphere_raster();
    let radiance = forward(&raster, &latlong, true_albedo);
    let from = |probe: &Probe| {
        let e = build(probe, &Method::Exact { level: 0 }).unwrap();
        solve(raster.clone(), &captured(&radiance), e.as_ref(), probe, &SolveOptions::default()).unwrap()
    };
    let (a, b) = (from(&latlong), from(&ball));
    assert!(a.rim_share.is_none());
    let rim = b.rim_share.as_ref().unwrap();
    let mut compared = 0;
    for i in 0..W * H {
        if a.status[i] != TexelStatus::Valid || rim[i] > 0.2 {
            continue;
        }
        compared += 1;
        for c in 0..3 {
            let (x, y) = (a.albedo.pixels()[i][c], b.albedo.pixels()[i][c]);
            assert!((x - y).abs() < 0.02 * x, "texel {i}: {x} vs {y}, rim share {}", rim[i]);
        }
    }
    assert!(compared > 1000);
    // Texels facing the camera's back see mostly rim; those facing the camera see none of it.
    let (a, raster) = (&a, &raster);
    let facing = |z: f32| {
        (0..W * H).filter(move |&i| a.status[i] == TexelStatus::Valid && raster.normal[i][2] * z > 0.95)
    };
    assert!(facing(1.0).all(|i| rim[i] < 0.05 && b.confidence[i] > a.confidence[i] * 0.9));
    assert!(facing(-1.0).all(|i| rim[i] > 0.3 && b.confidence[i] < a.confidence[i]));
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let probe = sky(0.0);
    let raster = sphere_raster();
    let e = build(&probe, &Method::Exact { level: 2 }).unwrap();
    let wrong = HdrImage::filled(W / 2, H, [0.5; 3]);
    let err =
        solve(raster.clone(), &captured(&wrong), e.as_ref(), &probe, &SolveOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::SizeMismatch, "{err}");
    let mut nan = HdrImage::filled(W, H, [0.5; 3]);
    nan.set(3, 4, [f32::NAN, 0.0, 0.0]);
    let err =
        solve(raster.clone(), &captured(&nan), e.as_ref(), &probe, &SolveOptions::default()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::BadPixels, "{err}");
    assert!(err.to_string().contains("x=3, y=4"), "{err}");
    // A floor of 1 would invalidate every texel; a reference albedo above 1 is no surface.
    let radiance = HdrImage::filled(W, H, [0.5; 3]);
    let floor = SolveOptions { floor: 1.0, ..SolveOptions::default() };
    let err = solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &floor).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::InvalidOption, "{err}");
}

#[test]
fn the_gutter_grows_the_map_beyond_the_islands() {
    let probe = sky(0.0);
    // A quad facing the sky, mapped onto the middle of the texture with a margin to grow into.
    let mesh = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 0.0, -1.0), Vec3::NEG_Z],
        normals: vec![Vec3::Y; 4],
        uvs: [[0.25, 0.75], [0.75, 0.75], [0.75, 0.25], [0.25, 0.25]].map(Vec2::from).to_vec(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Mesh::default()
    };
    let raster = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(64, 64) }).unwrap();
    let radiance = HdrImage::filled(64, 64, [0.5; 3]);
    let e = build(&probe, &Method::Exact { level: 2 }).unwrap();
    let mut solution =
        solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &SolveOptions::default()).unwrap();
    fill(&mut solution, Fill::PushPull);
    dilate_gutter(&mut solution, 4);
    // The island is 32 × 32 texels; four passes add a ring 4 wide: 40² − 32² texels.
    assert_eq!(solution.counts.gutter, 40 * 40 - 32 * 32);
    assert!(
        solution.confidence.iter().zip(&solution.status).all(|(c, s)| *s == TexelStatus::Valid || *c == 0.0)
    );
}

#[test]
fn a_uniformly_lit_texel_is_trusted_as_far_as_it_is_covered() {
    // Under a constant sky every normal gets the same E, far above the 1% floor, so the only
    // doubt left is coverage. The quad's right edge, at u = 10.5/16, halves column 10: two of
    // its four columns of coverage samples fall inside.
    let probe = Probe::new(HdrImage::filled(32, 16, [1.0; 3]), Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let (u0, u1, v0, v1) = (4.0 / 16.0, 10.5 / 16.0, 4.0 / 16.0, 12.0 / 16.0);
    let mesh = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 0.0, -1.0), Vec3::NEG_Z],
        normals: vec![Vec3::Y; 4],
        uvs: [[u0, v1], [u1, v1], [u1, v0], [u0, v0]].map(Vec2::from).to_vec(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Mesh::default()
    };
    let raster = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(16, 16) }).unwrap();
    let radiance = HdrImage::filled(16, 16, [0.5; 3]);
    let e = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let solution = solve(raster, &captured(&radiance), e.as_ref(), &probe, &SolveOptions::default()).unwrap();
    assert_eq!((solution.counts.covered, solution.counts.valid), (7 * 8, 7 * 8));
    for (i, c) in solution.confidence.iter().enumerate() {
        let (x, y) = (i % 16, i / 16);
        let expect = match (x, y) {
            (4..=9, 4..=11) => 1.0,
            (10, 4..=11) => 0.5,
            _ => 0.0,
        };
        assert_eq!(*c, expect, "texel ({x}, {y})");
    }
}

#[test]
fn a_black_probe_leaves_every_texel_unsolved_and_nothing_non_finite() {
    let probe = Probe::new(HdrImage::filled(64, 32, [0.0; 3]), Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let raster = sphere_raster();
    let radiance = HdrImage::filled(W, H, [0.5; 3]);
    for method in [Method::Exact { level: 0 }, Method::Sh { order: 2, window: Window::None }] {
        let e = build(&probe, &method).unwrap();
        let mut solution =
            solve(raster.clone(), &captured(&radiance), e.as_ref(), &probe, &SolveOptions::default())
                .unwrap();
        assert_eq!(solution.counts.valid, 0);
        assert_eq!(solution.counts.below_floor, solution.counts.covered);
        fill(&mut solution, Fill::PushPull);
        dilate_gutter(&mut solution, 4);
        assert!(solution.albedo.pixels().iter().all(|p| p.iter().all(|c| c.is_finite())));
        assert!(solution.confidence.iter().all(|c| *c == 0.0));
    }
}

/// `classify` from a table: each row is (normal, clipped, E/π, floor) and the status it gives.
#[test]
fn classify_follows_the_order_no_normal_clipped_floor() {
    let n = Some(Direction::Y);
    let floor = [0.1, 0.1, 0.1];
    let table = [
        (None, false, [1.0; 3], TexelStatus::NoNormal),
        (None, true, [0.0; 3], TexelStatus::NoNormal),
        (n, true, [1.0; 3], TexelStatus::Clipped),
        (n, true, [0.0; 3], TexelStatus::Clipped),
        (n, false, [0.05, 1.0, 1.0], TexelStatus::BelowFloor),
        (n, false, [1.0, 1.0, 0.099], TexelStatus::BelowFloor),
        (n, false, [0.1, 0.1, 0.1], TexelStatus::Valid),
        (n, false, [2.0, 3.0, 0.5], TexelStatus::Valid),
    ];
    for (normal, clipped, e, want) in table {
        assert_eq!(classify(normal, clipped, e, floor), want, "{normal:?} {clipped} {e:?}");
    }
    // A zero floor still refuses a black channel: nothing divides by zero.
    assert_eq!(classify(n, false, [1.0, 0.0, 1.0], [0.0; 3]), TexelStatus::BelowFloor);
}
