//! Mapping geometry against closed forms, symmetries and round trips.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};
use proptest::prelude::*;
use relume_probe::{Direction, Geometry, HdrImage, Mapping, Probe, Rotation};

fn geometry(mapping: Mapping, n: usize) -> Geometry {
    let (w, h) = mapping.size_for(n);
    Geometry::new(mapping, w, h).unwrap()
}

fn dir(x: f32, y: f32, z: f32) -> Direction {
    Direction::new(Vec3::new(x, y, z)).unwrap()
}

fn close(a: Direction, b: Direction, tol: f32) -> bool {
    a.angle_to(b) < tol
}

#[test]
fn latlong_follows_the_openexr_convention() {
    let g = geometry(Mapping::LatLong, 512);
    // Image centre looks toward +Z, u = 0 toward −Z, u = 0.25 toward +X, top row +Y.
    let at = |u: f32, v: f32| g.direction_at(u * 512.0, v * 256.0).unwrap();
    assert!(close(at(0.5, 0.5), Direction::Z, 1e-5));
    assert!(close(at(0.0, 0.5), Direction::NEG_Z, 1e-5));
    assert!(close(at(0.25, 0.5), Direction::X, 1e-5));
    assert!(close(at(0.75, 0.5), Direction::NEG_X, 1e-5));
    assert!(close(at(0.3, 0.0), Direction::Y, 1e-5));
    assert!(close(at(0.3, 1.0), Direction::NEG_Y, 1e-5));
    // Pixel centres sit at ((x+½)/W, (y+½)/H).
    let d = g.pixel_direction(0, 0).unwrap();
    let (theta, phi) = (PI / 512.0, 2.0 * PI * 0.5 / 512.0);
    let expect = dir((phi.sin() * theta.sin()) as f32, theta.cos() as f32, (-phi.cos() * theta.sin()) as f32);
    assert!(close(d, expect, 1e-6));
}

#[test]
fn mirror_ball_follows_the_paper_and_mitsuba() {
    let g = geometry(Mapping::MirrorBall, 512);
    // Centre toward the camera (+Z), the rim behind the ball (−Z).
    assert!(close(g.direction_at(256.0, 256.0).unwrap(), Direction::Z, 1e-5));
    assert!(close(g.direction_at(512.0, 256.0).unwrap(), Direction::NEG_Z, 1e-3));
    // Halfway to the right edge the normal is 30° off the view: the reflection is 60° toward +X.
    let d = g.direction_at(384.0, 256.0).unwrap();
    assert!(close(d, dir(60f32.to_radians().sin(), 0.0, 60f32.to_radians().cos()), 1e-5));
    // At a = 1/√2 the normal is 45° off, so the reflection points along +X; image up is +Y.
    let r = std::f32::consts::FRAC_1_SQRT_2;
    assert!(close(g.direction_at((1.0 + r) * 256.0, 256.0).unwrap(), Direction::X, 1e-4));
    assert!(close(g.direction_at(256.0, (1.0 - r) * 256.0).unwrap(), Direction::Y, 1e-4));
    // The sidecar's formula: n = (x, y, √(1−x²−y²)), d = (2zx, 2zy, 2z²−1).
    let (x, y) = (0.3f32, -0.45f32);
    let z = (1.0 - x * x - y * y).sqrt();
    let d = g.direction_at((x + 1.0) * 256.0, (1.0 - y) * 256.0).unwrap();
    assert!(close(d, dir(2.0 * z * x, 2.0 * z * y, 2.0 * z * z - 1.0), 1e-5));
    assert!(g.pixel_direction(0, 0).is_none(), "corners lie outside the ball");
}

#[test]
fn angular_map_is_linear_in_angle() {
    let g = geometry(Mapping::Angular, 200);
    assert!(close(g.direction_at(100.0, 100.0).unwrap(), Direction::Z, 1e-5));
    // r = ½ is 90° from +Z: right is +X, up is +Y.
    assert!(close(g.direction_at(150.0, 100.0).unwrap(), Direction::X, 1e-5));
    assert!(close(g.direction_at(100.0, 50.0).unwrap(), Direction::Y, 1e-5));
    let d = g.direction_at(100.0 + 25.0, 100.0).unwrap();
    assert!((d.z() - (PI as f32 / 4.0).cos()).abs() < 1e-5);
}

#[test]
fn cube_strip_matches_openexr_face_table() {
    // ImfEnvmap.cpp, with positionInFace at pixel centres: face f occupies rows f·N..(f+1)·N.
    let n = 16;
    let g = geometry(Mapping::CubeStrip, n);
    let centre = |f: usize| g.direction_at(n as f32 * 0.5, (f as f32 + 0.5) * n as f32).unwrap();
    for (f, axis) in
        [Direction::X, Direction::NEG_X, Direction::Y, Direction::NEG_Y, Direction::Z, Direction::NEG_Z]
            .into_iter()
            .enumerate()
    {
        assert!(close(centre(f), axis, 1e-5), "face {f}");
    }
    // OpenEXR: +X face, column grows with z, row grows toward −y.
    let top_left = g.direction_at(0.0, 0.0).unwrap();
    assert!(close(top_left, dir(1.0, 1.0, -1.0), 1e-5));
    // +Z face: column grows toward −x (viewed from inside, right-handed).
    let z_left = g.direction_at(0.0, 4.5 * n as f32).unwrap();
    assert!(close(z_left, dir(1.0, 0.0, 1.0), 1e-5));
    // +Y face: top row is z = +1; −Y face: top row is z = −1.
    assert!(close(g.direction_at(0.5 * n as f32, 2.0 * n as f32).unwrap(), dir(0.0, 1.0, 1.0), 1e-5));
    assert!(close(g.direction_at(0.5 * n as f32, 3.0 * n as f32).unwrap(), dir(0.0, -1.0, -1.0), 1e-5));
}

#[test]
fn crosses_follow_the_opengl_table() {
    let n = 8.0f32;
    let h = geometry(Mapping::CubeCrossH, 8);
    // +Z in the middle tile; OpenGL: sc = +rx, tc = −ry.
    assert!(close(h.direction_at(1.5 * n, 1.5 * n).unwrap(), Direction::Z, 1e-5));
    assert!(close(h.direction_at(2.0 * n, 1.5 * n).unwrap(), dir(1.0, 0.0, 1.0), 1e-5));
    assert!(close(h.direction_at(1.5 * n, 0.5 * n).unwrap(), Direction::Y, 1e-5));
    assert!(close(h.direction_at(3.5 * n, 1.5 * n).unwrap(), Direction::NEG_Z, 1e-5));
    assert!(h.direction_at(0.5 * n, 0.5 * n).is_none(), "empty tile");
    let v = geometry(Mapping::CubeCrossV, 8);
    // −Z hangs under −Y, turned so that its top edge meets −Y's bottom edge (z = −1, y = −1).
    assert!(close(v.direction_at(1.5 * n, 3.5 * n).unwrap(), Direction::NEG_Z, 1e-5));
    assert!(close(v.direction_at(1.5 * n, 3.0 * n).unwrap(), dir(0.0, -1.0, -1.0), 1e-5));
    assert!(close(v.direction_at(1.5 * n, 3.0 * n - 0.01).unwrap(), dir(0.0, -1.0, -1.0), 1e-2));
}

/// The solid angle of a spherical triangle (Van Oosterom & Strackee), for an independent check.
fn triangle_solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let num = a.dot(b.cross(c)).abs();
    let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
    2.0 * num.atan2(den)
}

/// A pixel's solid angle by tessellating its footprint into fine spherical triangles.
fn tessellated_solid_angle(g: &Geometry, x: usize, y: usize) -> f64 {
    let k = 48;
    let mut total = 0.0;
    let d = |i: usize, j: usize| -> Option<DVec3> {
        // Stay a hair inside the pixel, so that a tile edge does not jump to the next face.
        let f = |i: usize| (i as f32 / k as f32).min(1.0 - 2e-5);
        let v = g.direction_at(x as f32 + f(i), y as f32 + f(j))?.vec();
        Some(DVec3::new(v.x as f64, v.y as f64, v.z as f64).normalize())
    };
    for j in 0..k {
        for i in 0..k {
            if let (Some(a), Some(b), Some(c), Some(e)) = (d(i, j), d(i + 1, j), d(i + 1, j + 1), d(i, j + 1))
            {
                total += triangle_solid_angle(a, b, c) + triangle_solid_angle(a, c, e);
            }
        }
    }
    total
}

#[test]
fn solid_angles_match_tessellation() {
    for mapping in Mapping::ALL {
        let g = geometry(mapping, 16);
        let mut checked = 0;
        let spots = [
            (0.02, 0.02),
            (0.2, 0.07),
            (0.45, 0.45),
            (0.33, 0.6),
            (0.13, 0.9),
            (0.99, 0.99),
            (0.5, 0.2),
            (0.3, 0.4),
            (0.6, 0.5),
        ];
        for (fx, fy) in spots {
            let (x, y) = ((fx * g.width() as f64) as usize, (fy * g.height() as f64) as usize);
            // Interior pixels only: at a rim the tessellation drops partial cells.
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
            if corners.iter().any(|(dx, dy): &(f32, f32)| {
                let (dx, dy) = (dx.min(1.0 - 2e-5), dy.min(1.0 - 2e-5));
                g.direction_at(x as f32 + dx, y as f32 + dy).is_none()
            }) {
                continue;
            }
            let exact = g.solid_angle(x, y);
            let tess = tessellated_solid_angle(&g, x, y);
            assert!(
                (exact - tess).abs() < 2e-4 * exact,
                "{mapping:?} ({x},{y}): exact {exact} vs tessellated {tess}"
            );
            checked += 1;
        }
        assert!(checked >= 3, "{mapping:?}: too few interior pixels checked");
    }
}

#[test]
fn solid_angles_sum_to_the_sphere() {
    for mapping in Mapping::ALL {
        for n in [1usize, 2, 7, 64, 256] {
            let (w, h) = mapping.size_for(n);
            let g = Geometry::new(mapping, w, h).unwrap();
            let sum: f64 = g.solid_angles().iter().sum();
            assert!((sum - 4.0 * PI).abs() < 1e-6 * 4.0 * PI, "{mapping:?} {w}x{h}: {sum}");
        }
    }
}

#[test]
fn mirror_ball_pixels_are_equal_area_inside_the_disc() {
    let g = geometry(Mapping::MirrorBall, 64);
    // dΩ = 4 da db, and one pixel is (2/64)² in (a, b).
    let expect = 4.0 * (2.0f64 / 64.0).powi(2);
    assert!((g.solid_angle(32, 32) - expect).abs() < 1e-12);
    assert!((g.solid_angle(20, 40) - expect).abs() < 1e-12);
}

#[test]
fn constant_probe_stays_constant_under_every_conversion() {
    for from in Mapping::ALL {
        let (w, h) = from.size_for(24);
        let probe = Probe::new(HdrImage::filled(w, h, [0.5, 1.0, 2.0]), from, Rotation::IDENTITY).unwrap();
        for to in Mapping::ALL {
            for n in [8, 40] {
                let (w2, h2) = to.size_for(n);
                let out = probe.resample(to, w2, h2, Rotation::yaw_degrees(33.0)).unwrap();
                let g = out.geometry();
                for (i, p) in out.image().pixels().iter().enumerate() {
                    if g.is_valid(i % w2, i / w2) {
                        for (c, expect) in [0.5, 1.0, 2.0].iter().enumerate() {
                            assert!((p[c] - expect).abs() < 1e-5 * expect, "{from:?} -> {to:?}: {p:?}");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn one_bright_texel_is_found_in_its_direction() {
    let target = dir(0.3, 0.5, -0.81);
    for mapping in Mapping::ALL {
        let (w, h) = mapping.size_for(64);
        let g = Geometry::new(mapping, w, h).unwrap();
        let (x, y) = g.pixel_of(target);
        let mut img = HdrImage::filled(w, h, [0.01; 3]);
        img.set(x, y, [1e4; 3]);
        let probe = Probe::new(img, mapping, Rotation::IDENTITY).unwrap();
        let found = probe.stats().brightest_direction;
        // Within one texel of the target: 64 texels span at most 2π, so 0.1 rad is generous.
        assert!(found.angle_to(target) < 0.1, "{mapping:?}: {found:?}");
    }
}

#[test]
fn rotation_moves_the_brightest_direction() {
    // A yaw of 90° takes +Z to +X.
    let mut img = HdrImage::filled(64, 32, [0.0; 3]);
    let g = Geometry::new(Mapping::LatLong, 64, 32).unwrap();
    let (x, y) = g.pixel_of(Direction::Z);
    img.set(x, y, [1.0; 3]);
    let probe = Probe::new(img, Mapping::LatLong, Rotation::yaw_degrees(90.0)).unwrap();
    assert!(probe.stats().brightest_direction.angle_to(Direction::X) < 0.1);
}

#[test]
fn presets_put_the_centre_where_their_documents_say() {
    use relume_probe::LatLongConvention;
    let g = geometry(Mapping::LatLong, 64);
    let centre = g.direction_at(32.0, 16.0).unwrap();
    let quarter = g.direction_at(16.0, 16.0).unwrap();
    // Blender: centre toward +X_blender = relume +X; u = 0.25 toward +Y_blender = relume −Z.
    for c in [LatLongConvention::Blender, LatLongConvention::ThreeJs] {
        let r = c.rotation();
        assert!(close(centre.rotated(&r), Direction::X, 1e-5));
        assert!(close(quarter.rotated(&r), Direction::NEG_Z, 1e-5));
    }
    // three.js' equirectUv: u = atan2(z, x)/2π + ½, so u = 0.75 looks toward +Z.
    let three = geometry(Mapping::LatLong, 64)
        .direction_at(48.0, 16.0)
        .unwrap()
        .rotated(&LatLongConvention::ThreeJs.rotation());
    assert!(close(three, Direction::Z, 1e-5));
}

#[test]
fn cube_sampling_is_continuous_across_face_edges() {
    // A smooth field sampled from a cube stays smooth where faces meet.
    let field = |d: Direction| 1.0 + 0.5 * d.x() + 0.25 * d.y() - 0.3 * d.z();
    for mapping in [Mapping::CubeStrip, Mapping::CubeCrossH, Mapping::CubeCrossV, Mapping::CubeFaces] {
        let (w, h) = mapping.size_for(32);
        let g = Geometry::new(mapping, w, h).unwrap();
        let img = HdrImage::from_fn(w, h, |x, y| [g.pixel_direction(x, y).map(field).unwrap_or(0.0); 3]);
        for d in [
            dir(1.0, 1.0, 0.3),
            dir(-1.0, 0.2, 1.0),
            dir(0.4, -1.0, -1.0),
            dir(1.0, 1.0, 1.0),
            dir(-1.0, -1.0, -1.0),
        ] {
            let got = g.sample(&img, d)[0];
            assert!((got - field(d)).abs() < 0.02, "{mapping:?} {d:?}: {got} vs {}", field(d));
        }
    }
}

fn any_direction() -> impl Strategy<Value = Direction> {
    (-1.0f32..1.0, 0.0f32..std::f32::consts::TAU).prop_map(|(z, phi)| {
        let r = (1.0 - z * z).max(0.0).sqrt();
        Direction::new(Vec3::new(r * phi.cos(), r * phi.sin(), z)).unwrap_or(Direction::Y)
    })
}

fn any_mapping() -> impl Strategy<Value = Mapping> {
    proptest::sample::select(Mapping::ALL.to_vec())
}

proptest! {
    /// The fast floor is std's for every f32, huge, tiny, negative and non-finite included.
    #[test]
    fn floor_is_std_floor(bits in any::<u32>()) {
        let v = f32::from_bits(bits);
        let (got, expect) = (relume_probe::mapping::floor(v), v.floor());
        prop_assert!(got == expect || (got.is_nan() && expect.is_nan()), "{v}: {got} vs {expect}");
    }
}

#[test]
fn floor_at_the_edges() {
    for v in
        [-0.5f32, -1.0, -1.5, 0.0, -0.0, 0.999_999_94, 8_388_607.5, -8_388_607.5, 8_388_608.0, -1e30, 1e30]
    {
        assert_eq!(relume_probe::mapping::floor(v), v.floor(), "{v}");
    }
}

proptest! {
    /// `least_reliability` bounds every direction's reliability from below, and where it says
    /// every direction is trusted (1), each one is.
    #[test]
    fn least_reliability_bounds_every_direction(d in any_direction(), mapping in any_mapping()) {
        let g = geometry(mapping, 16);
        prop_assert!(g.reliability(d) >= g.least_reliability(), "{:?} {:?}", mapping, d);
        if g.least_reliability() == 1.0 {
            prop_assert_eq!(g.reliability(d), 1.0);
        }
    }
}

#[test]
fn only_the_mirror_ball_has_unreliable_directions() {
    for mapping in Mapping::ALL {
        let g = geometry(mapping, 16);
        let ball = mapping == Mapping::MirrorBall;
        assert_eq!(g.least_reliability(), if ball { 0.0 } else { 1.0 }, "{mapping:?}");
    }
    // Toward −Z the ball's reliability does fall to the bound.
    let toward_back = dir(0.0, 0.01, -1.0);
    assert!(geometry(Mapping::MirrorBall, 16).reliability(toward_back) < 0.01);
}

proptest! {
    /// Bilinear interpolation is exact on a linear field: on an image whose pixels hold their own
    /// column and row, every cube lookup whose four taps lie on its face reads back the point
    /// it looked at, less the half pixel to the first tap's centre.
    #[test]
    fn cube_lookups_inside_a_face_interpolate_the_pixel_grid(d in any_direction(), mapping in any_mapping()) {
        let Some(n) = geometry(mapping, 12).face_size() else { return Ok(()) };
        let g = geometry(mapping, 12);
        let img = HdrImage::from_fn(g.width(), g.height(), |x, y| [x as f32, y as f32, 1.0]);
        let (px, py) = g.point_of(d);
        let inside = |p: f32| (1.0..n as f32 - 1.0).contains(&(p % n as f32));
        prop_assume!(inside(px) && inside(py));
        let got = g.sample(&img, d);
        prop_assert!((got[0] - (px - 0.5)).abs() < 1e-4 && (got[1] - (py - 0.5)).abs() < 1e-4, "{:?} at {:?}", got, (px, py));
    }
}

proptest! {
    // A lat-long finds a pixel's points from shared row and column angles; every mapping must
    // give what the point-by-point lookup gives, to the bit, in the order it documents.
    #[test]
    fn sub_pixel_directions_are_the_points_looked_up_one_by_one(mapping in any_mapping(), n in 1usize..300, fx in 0.0f64..1.0, fy in 0.0f64..1.0, parts in 1usize..6) {
        let g = geometry(mapping, n);
        let (x, y) = ((fx * g.width() as f64) as usize, (fy * g.height() as f64) as usize);
        let at = |k: usize| (k as f32 + 0.5) / parts as f32;
        let one_by_one: Vec<_> = (0..parts * parts)
            .map(|k| g.direction_and_density(x as f32 + at(k % parts), y as f32 + at(k / parts)))
            .collect();
        prop_assert_eq!(g.sub_pixel_directions(x, y, parts), one_by_one, "{:?} pixel ({}, {})", mapping, x, y);
    }

    // Solid angles from what the pixels share (a row, a face) must be each pixel's own, to the
    // bit, and 0 where a cross layout has no face.
    #[test]
    fn shared_solid_angles_are_each_pixels_own(mapping in any_mapping(), n in 1usize..200, fx in 0.0f64..1.0, fy in 0.0f64..1.0) {
        let g = geometry(mapping, n);
        let (x, y) = ((fx * g.width() as f64) as usize, (fy * g.height() as f64) as usize);
        let shared = g.shared_solid_angles();
        prop_assert_eq!(shared.at(x, y), g.solid_angle(x, y), "{:?} pixel ({}, {})", mapping, x, y);
        prop_assert_eq!(shared.at_index(y * g.width() + x), g.solid_angle(x, y));
    }

    #[test]
    fn pixel_to_direction_to_pixel_is_identity(mapping in any_mapping(), n in 1usize..300, fx in 0.0f64..1.0, fy in 0.0f64..1.0) {
        let g = geometry(mapping, n);
        let (x, y) = ((fx * g.width() as f64) as usize, (fy * g.height() as f64) as usize);
        if let Some(d) = g.pixel_direction(x, y) {
            prop_assert_eq!(g.pixel_of(d), (x, y), "{:?} {}x{}", mapping, g.width(), g.height());
        }
    }

    #[test]
    fn direction_to_pixel_to_direction_lands_within_half_a_texel(mapping in any_mapping(), n in 4usize..300, d in any_direction()) {
        let g = geometry(mapping, n);
        let (x, y) = g.pixel_of(d);
        if let Some(centre) = g.pixel_direction(x, y) {
            let (px, py) = g.point_of(d);
            let (cx, cy) = g.point_of(centre);
            // The direction falls in its pixel, and that pixel's centre maps back to itself.
            prop_assert!((px - (x as f32 + 0.5)).abs() <= 0.5 + 1e-3 && (py - (y as f32 + 0.5)).abs() <= 0.5 + 1e-3, "{:?} lands at ({}, {}) outside pixel ({}, {})", mapping, px, py, x, y);
            prop_assert!((cx - (x as f32 + 0.5)).abs() < 2e-3 && (cy - (y as f32 + 0.5)).abs() < 2e-3, "{:?} centre maps to ({}, {})", mapping, cx, cy);
        }
    }
}

proptest! {
    #[test]
    fn fast_atan2_matches_libm(y in -1e3f32..1e3, x in -1e3f32..1e3) {
        let ours = relume_probe::mapping::atan2(y, x) as f64;
        let exact = (y as f64).atan2(x as f64);
        prop_assert!((ours - exact).abs() < 5e-7, "atan2({}, {}) = {} vs {}", y, x, ours, exact);
    }
}

#[test]
fn cube_row_lays_faces_left_to_right() {
    let g = geometry(Mapping::CubeRow, 8);
    let axes =
        [Direction::X, Direction::NEG_X, Direction::Y, Direction::NEG_Y, Direction::Z, Direction::NEG_Z];
    for (f, axis) in axes.into_iter().enumerate() {
        assert!(close(g.direction_at((f as f32 + 0.5) * 8.0, 4.0).unwrap(), axis, 1e-5), "face {f}");
    }
    // OpenGL +Z: sc = +rx, so the +Z tile's right edge meets x = +1.
    assert!(close(g.direction_at(5.0 * 8.0 - 1e-3, 4.0).unwrap(), dir(1.0, 0.0, 1.0), 1e-3));
}

#[test]
fn mapping_detection_follows_the_aspect_ratio() {
    assert_eq!(Mapping::detect(1024, 512), Ok(Mapping::LatLong));
    assert_eq!(Mapping::detect(256, 1536), Ok(Mapping::CubeStrip));
    assert_eq!(Mapping::detect(1536, 256), Ok(Mapping::CubeRow));
    assert_eq!(Mapping::detect(1024, 768), Ok(Mapping::CubeCrossH));
    assert_eq!(Mapping::detect(768, 1024), Ok(Mapping::CubeCrossV));
    assert_eq!(Mapping::detect(512, 512).unwrap_err().kind(), relume_probe::ErrorKind::UnknownMapping);
    assert_eq!(Mapping::detect(500, 312).unwrap_err().kind(), relume_probe::ErrorKind::UnknownMapping);
    assert!(Mapping::detect(500, 300).is_err());
}

#[test]
fn mirror_ball_reliability_falls_to_zero_at_the_blind_spot() {
    let g = geometry(Mapping::MirrorBall, 64);
    assert!((g.reliability(Direction::Z) - 1.0).abs() < 1e-6);
    assert!(g.reliability(Direction::NEG_Z).abs() < 1e-6);
    // +X is reflected where the ball normal is 45° off the view: n·v = cos 45°.
    assert!((g.reliability(Direction::X) - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-6);
    assert_eq!(geometry(Mapping::LatLong, 64).reliability(Direction::NEG_Z), 1.0);
}

#[test]
fn latlong_sampling_wraps_across_the_seam() {
    let g = geometry(Mapping::LatLong, 16);
    let img = HdrImage::from_fn(16, 8, |x, _| {
        [if x == 0 {
            1.0
        } else if x == 15 {
            3.0
        } else {
            0.0
        }; 3]
    });
    // u = 0 lies halfway between the last and the first column's centres.
    let d = g.direction_at(0.0, 4.0).unwrap();
    assert!((g.sample(&img, d)[0] - 2.0).abs() < 1e-4);
}

#[test]
fn mapping_names_are_unique_and_round_trip() {
    for m in Mapping::ALL {
        assert_eq!(Mapping::from_name(m.name()), Some(m));
    }
    assert_eq!(Mapping::from_name("sphere"), None);
}
