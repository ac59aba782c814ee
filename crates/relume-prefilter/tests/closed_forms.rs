//! Prefiltering against closed forms, published constants and symmetries.

use relume_prefilter::metrics::fibonacci;
use relume_prefilter::sh::{self, Window};
use relume_prefilter::{McLookup, McParams, McSampling, Method, build};
use relume_probe::{Direction, Geometry, HdrImage, Mapping, Probe, Rotation};

fn probe_from(mapping: Mapping, n: usize, f: impl Fn(Direction) -> [f32; 3]) -> Probe {
    let (w, h) = mapping.size_for(n);
    let g = Geometry::new(mapping, w, h).unwrap();
    let img = HdrImage::from_fn(w, h, |x, y| g.pixel_direction(x, y).map(&f).unwrap_or([0.0; 3]));
    Probe::new(img, mapping, Rotation::IDENTITY).unwrap()
}

fn every_method() -> Vec<Method> {
    vec![
        Method::Exact { level: 0 },
        Method::Exact { level: 2 },
        Method::Sh { order: 2, window: Window::None },
        Method::Sh { order: 6, window: Window::Hann },
        Method::Mc(McParams { samples: 64, ..McParams::default() }),
        Method::Mc(McParams {
            samples: 64,
            sampling: McSampling::Mis,
            lookup: McLookup::Filtered,
            ..McParams::default()
        }),
        Method::Hybrid(Default::default()),
        Method::Table { level: 2, face: 16 },
    ]
}

#[test]
fn constant_probe_gives_its_radiance_for_every_normal() {
    let l = [0.25f32, 1.0, 4.0];
    // The exact sum's only approximation is the horizon cutting through a pixel, which shrinks
    // with the pixel size squared: 1e-5 needs probes of the usual 1k size.
    for (mapping, n) in [(Mapping::LatLong, 1024), (Mapping::CubeStrip, 256), (Mapping::MirrorBall, 512)] {
        let probe = probe_from(mapping, n, |_| l);
        for method in every_method() {
            let e = build(&probe, &method).unwrap();
            // Exact at level 0 is the reference: 1e-5. Mirror-ball rim slivers and MC's
            // bilinear lookups cost a little more elsewhere.
            let tol = match (&method, mapping) {
                (Method::Exact { level: 0 }, Mapping::LatLong | Mapping::CubeStrip) => 1e-5,
                // Cosine sampling of a constant is exact; MIS spends half its samples on light
                // directions, whose weights vary: 64 of them leave up to 10% of noise (measured).
                (Method::Mc(McParams { sampling: McSampling::Mis, .. }), _) => 0.15,
                (_, Mapping::MirrorBall) => 1e-2,
                _ => 1e-4,
            };
            for n in fibonacci(200) {
                let v = e.eval(n);
                for c in 0..3 {
                    assert!(
                        (v[c] - l[c]).abs() <= tol * l[c],
                        "{} on {mapping:?} at {n:?}: {v:?}",
                        method.label()
                    );
                }
            }
        }
    }
}

#[test]
fn linear_probe_gives_a_plus_two_thirds_b_dot_n() {
    // L(d) = a + b·d gives E/π = a + (2/3) b·n.
    let (a, b) = (1.0f32, glam::Vec3::new(0.3, -0.5, 0.2));
    let probe = probe_from(Mapping::LatLong, 1024, |d| [a + b.dot(d.vec()); 3]);
    for method in [
        Method::Exact { level: 0 },
        Method::Sh { order: 1, window: Window::None },
        Method::Sh { order: 2, window: Window::None },
    ] {
        let e = build(&probe, &method).unwrap();
        for n in fibonacci(300) {
            let want = a + 2.0 / 3.0 * b.dot(n.vec());
            let got = e.eval(n)[0];
            assert!(
                (got - want).abs() < 1e-5 * want.abs().max(1.0),
                "{} at {n:?}: {got} vs {want}",
                method.label()
            );
        }
    }
}

#[test]
fn a_bright_upper_hemisphere_gives_one_plus_cos_over_two() {
    // L = 1 above the horizon and 0 below: E/π(n) = (1 + n_y)/2. Every normal sees part of
    // the light at a grazing angle, which is where skipping sources below n's horizon could go
    // wrong.
    let probe = probe_from(Mapping::LatLong, 1024, |d| [if d.y() > 0.0 { 1.0 } else { 0.0 }; 3]);
    for (level, tolerance) in [(0, 2e-5), (2, 2e-4), (4, 3e-3)] {
        let e = build(&probe, &Method::Exact { level }).unwrap();
        let mut worst = 0.0f32;
        for n in fibonacci(2000) {
            let want = (1.0 + n.y()) / 2.0;
            worst = worst.max((e.eval(n)[0] - want).abs());
        }
        eprintln!("upper hemisphere, exact level {level}: max error {worst:.2e}");
        assert!(worst < tolerance, "level {level}: {worst}");
    }
}

#[test]
fn basis_matches_ramamoorthi_hanrahan_constants() {
    let (x, y, z) = (0.36f64, -0.48, 0.8);
    let mut out = [0.0; 9];
    sh::eval_basis(2, x, y, z, &mut out);
    // Ramamoorthi & Hanrahan 2001, eq. 3, in the order L00, L1-1, L10, L11, L2-2, L2-1, L20, L21, L22.
    let want = [
        0.282095,
        0.488603 * y,
        0.488603 * z,
        0.488603 * x,
        1.092548 * x * y,
        1.092548 * y * z,
        0.315392 * (3.0 * z * z - 1.0),
        1.092548 * x * z,
        0.546274 * (x * x - y * y),
    ];
    for (i, (g, w)) in out.iter().zip(want).enumerate() {
        assert!((g - w).abs() < 2e-6, "coefficient {i}: {g} vs {w}");
    }
    // Â_l: π, 2π/3, π/4, 0, −π/24 (Ramamoorthi & Hanrahan, eq. 9).
    let pi = std::f64::consts::PI;
    for (l, want) in [(0, pi), (1, 2.0 * pi / 3.0), (2, pi / 4.0), (3, 0.0), (4, -pi / 24.0)] {
        assert!((sh::clamped_cosine(l) - want).abs() < 1e-12, "Â_{l}");
    }
}

/// A unit vector from its polar angle about +Z and its azimuth.
fn unit(theta: f64, phi: f64) -> [f64; 3] {
    [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()]
}

proptest::proptest! {
    /// The addition theorem: Σ_m Y_lm(a) Y_lm(b) = (2l + 1)/4π · P_l(a·b), band by band, for
    /// the written-out orders ≤ 2 and the recurrence's above them alike.
    #[test]
    fn each_band_obeys_the_addition_theorem(
        (ta, pa) in (0.0f64..std::f64::consts::PI, 0.0f64..std::f64::consts::TAU),
        (tb, pb) in (0.0f64..std::f64::consts::PI, 0.0f64..std::f64::consts::TAU),
    ) {
        const ORDER: usize = 6;
        let (a, b) = (unit(ta, pa), unit(tb, pb));
        let (mut ya, mut yb) = ([0.0; 49], [0.0; 49]);
        sh::eval_basis(ORDER, a[0], a[1], a[2], &mut ya);
        sh::eval_basis(ORDER, b[0], b[1], b[2], &mut yb);
        let t = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        // Legendre polynomials by Bonnet's recurrence.
        let mut p = vec![1.0, t];
        for l in 1..ORDER {
            p.push(((2 * l + 1) as f64 * t * p[l] - l as f64 * p[l - 1]) / (l + 1) as f64);
        }
        for l in 0..=ORDER {
            let band = (l * l..(l + 1) * (l + 1)).map(|k| ya[k] * yb[k]).sum::<f64>();
            let want = (2 * l + 1) as f64 / (4.0 * std::f64::consts::PI) * p[l];
            proptest::prop_assert!((band - want).abs() <= 1e-12, "band {}: {} against {}", l, band, want);
        }
    }
}

#[test]
fn basis_is_orthonormal() {
    let order = 8;
    let n = sh::coefficient_count(order);
    let dirs = fibonacci(40_000);
    let mut gram = vec![0.0f64; n * n];
    let mut y = vec![0.0; n];
    for d in &dirs {
        sh::eval_basis(order, d.x() as f64, d.y() as f64, d.z() as f64, &mut y);
        for i in 0..n {
            for j in 0..n {
                gram[i * n + j] += y[i] * y[j] * 4.0 * std::f64::consts::PI / dirs.len() as f64;
            }
        }
    }
    for i in 0..n {
        for j in 0..n {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!((gram[i * n + j] - want).abs() < 2e-3, "<Y{i}, Y{j}> = {}", gram[i * n + j]);
        }
    }
}

#[test]
fn order_two_probe_is_reproduced_by_order_two_sh() {
    // A probe that is exactly a combination of Y_lm, l ≤ 2: its irradiance is Σ (Â_l/π) c_lm Y_lm.
    let c = [1.0, 0.2, -0.3, 0.25, 0.1, -0.15, 0.05, 0.12, -0.08];
    let field = |d: Direction| {
        let mut y = [0.0; 9];
        sh::eval_basis(2, d.x() as f64, d.y() as f64, d.z() as f64, &mut y);
        y.iter().zip(c).map(|(y, c)| y * c).sum::<f64>()
    };
    let probe = probe_from(Mapping::LatLong, 1024, |d| [field(d) as f32; 3]);
    let e = build(&probe, &Method::Sh { order: 2, window: Window::None }).unwrap();
    for n in fibonacci(300) {
        let mut y = [0.0; 9];
        sh::eval_basis(2, n.x() as f64, n.y() as f64, n.z() as f64, &mut y);
        let want: f64 = (0..9)
            .map(|i| {
                let l = (i as f64).sqrt() as usize;
                sh::clamped_cosine(l) / std::f64::consts::PI * c[i] * y[i]
            })
            .sum();
        let got = e.eval(n)[0] as f64;
        assert!((got - want).abs() < 1e-5, "{n:?}: {got} vs {want}");
    }
}

#[test]
fn rotating_the_probe_rotates_the_irradiance() {
    let sky = |d: Direction| [1.0 + 3.0 * d.x().max(0.0).powi(4) + d.y().max(0.0), 0.5, 0.2 + d.z().max(0.0)];
    let (w, h) = (256, 128);
    let g = Geometry::new(Mapping::LatLong, w, h).unwrap();
    let img = HdrImage::from_fn(w, h, |x, y| sky(g.pixel_direction(x, y).unwrap()));
    let base = Probe::new(img.clone(), Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let turned = Probe::new(img, Mapping::LatLong, Rotation::yaw_degrees(90.0)).unwrap();
    let r = Rotation::yaw_degrees(90.0);
    for method in [
        Method::Exact { level: 0 },
        Method::Sh { order: 3, window: Window::None },
        Method::Hybrid(Default::default()),
    ] {
        let (a, b) = (build(&base, &method).unwrap(), build(&turned, &method).unwrap());
        for n in fibonacci(100) {
            let (ea, eb) = (a.eval(n), b.eval(n.rotated(&r)));
            for c in 0..3 {
                assert!(
                    (ea[c] - eb[c]).abs() < 1e-4 * ea[c].max(1e-3),
                    "{}: {ea:?} vs {eb:?}",
                    method.label()
                );
            }
        }
    }
}

#[test]
fn a_table_converges_to_exact_with_the_square_of_its_face() {
    // A sky with a small, bright sun: the hardest smooth function a table has to hold.
    let sun = Direction::new(glam::Vec3::new(0.3, 0.8, -0.5)).unwrap();
    let probe = probe_from(Mapping::LatLong, 512, |d| {
        let s = if d.angle_to(sun) < 0.05 { 500.0 } else { 0.0 };
        [0.5 + s, 0.6 + s, 0.8 + s]
    });
    let exact = build(&probe, &Method::Exact { level: 0 }).unwrap();
    let dirs = fibonacci(2000);
    let reference = exact.eval_batch(&dirs);
    let error = |face| {
        let table = build(&probe, &Method::Table { level: 0, face }).unwrap();
        relume_prefilter::metrics::compare(&table.eval_batch(&dirs), &reference).norm_rms
    };
    let (coarse, fine) = (error(16), error(32));
    // Bilinear interpolation of a smooth function: the error falls by about 4 when the
    // spacing halves (between 3 and 5 allows for the cube's uneven texel spacing).
    assert!(coarse / fine > 3.0 && coarse / fine < 5.5, "{coarse} -> {fine}");
    assert!(fine < 2e-3, "{fine}");
}

#[test]
fn a_lower_order_projection_is_the_start_of_a_higher_one_bit_for_bit() {
    // auto projects once and gives every SH candidate up to that order the same coefficients:
    // each basis function's value must not depend on the order it is computed up to.
    let probe = probe_from(Mapping::MirrorBall, 64, |d| {
        [1.0 + d.x() * d.y(), 0.5 + d.z().powi(3), (3.0 * d.x()).sin().abs() + d.y().max(0.0) * 9.0]
    });
    let source = relume_prefilter::samples::PixelSource::from_probe(&probe, 0).unwrap();
    let high = sh::project(&source, sh::MAX_ORDER);
    for order in 0..sh::MAX_ORDER {
        let low = sh::project(&source, order);
        assert_eq!(low[..], high[..low.len()], "order {order}");
    }
}
