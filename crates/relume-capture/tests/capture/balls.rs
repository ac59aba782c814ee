//! Mirror balls from photos: a ball rendered into a textured frame with a stand must be found
//! to half a pixel, and two views of a real probe, each with its own photographer, must merge
//! into a probe better than either view where the other sees badly.

use glam::Vec3;
use relume_capture::{BallsOptions, find_ball, merge_balls};
use relume_probe::io::{ReadOptions, read_image};
use relume_probe::{Direction, ErrorKind, HdrImage, Mapping, Probe, Rotation, luminance};

/// A Poly Haven probe at 512×256.
fn probe() -> Option<Probe> {
    let path = relume_testkit::shared("probes/polyhaven_1k/adams_place_bridge_1k.hdr")?;
    let image = read_image(&path, &ReadOptions::default()).unwrap().image;
    let (pixels, w, h) = relume_testkit::box_downsample(image.pixels(), image.width(), image.height(), 2);
    Some(Probe::new(HdrImage::new(w, h, pixels).unwrap(), Mapping::LatLong, Rotation::IDENTITY).unwrap())
}

/// A hash in [0, 1).
fn hash(x: usize, y: usize) -> f32 {
    let mut h =
        (x as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (y as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    h ^= h >> 29;
    h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    ((h >> 40) as f32) / (1u64 << 24) as f32
}

/// A room wall with texture and noise, a dark stand under the ball, and the ball itself (80%
/// reflective chrome, the probe seen along −Z), 4×4 samples per pixel so that the rim is
/// anti-aliased as a lens would leave it.
fn ball_photo(probe: &Probe, (w, h): (usize, usize), (cx, cy, r): (f64, f64, f64)) -> HdrImage {
    let shade = |x: f64, y: f64| -> [f32; 3] {
        let (a, b) = ((x - cx) / r, (cy - y) / r);
        let r2 = a * a + b * b;
        if r2 <= 1.0 {
            let c = (1.0 - r2).sqrt();
            let d = Vec3::new((2.0 * c * a) as f32, (2.0 * c * b) as f32, (2.0 * c * c - 1.0) as f32);
            return probe.radiance(Direction::new(d).unwrap()).map(|v| 0.8 * v);
        }
        if (x - cx).abs() < 0.12 * r && y > cy {
            return [0.04, 0.035, 0.03];
        }
        let t =
            0.35 + 0.12 * ((x * 0.21).sin() * (y * 0.17).cos()) as f32 + 0.08 * hash(x as usize, y as usize);
        [t, 0.9 * t, 0.8 * t]
    };
    HdrImage::from_fn(w, h, |x, y| {
        let mut sum = [0.0f32; 3];
        for k in 0..16 {
            let (sx, sy) = (x as f64 + (k % 4) as f64 / 4.0 + 0.125, y as f64 + (k / 4) as f64 / 4.0 + 0.125);
            let v = shade(sx, sy);
            for c in 0..3 {
                sum[c] += v[c] / 16.0;
            }
        }
        sum
    })
}

#[test]
fn finds_a_rendered_ball_to_half_a_pixel() {
    let Some(probe) = probe() else { return };
    for (cx, cy, r) in [(301.37, 222.81, 97.3), (402.6, 180.2, 61.75)] {
        let photo = ball_photo(&probe, (640, 480), (cx, cy, r));
        let found = find_ball(&photo, "photo").unwrap();
        let c = found.circle;
        eprintln!(
            "truth ({cx}, {cy}) r {r}; found ({:.3}, {:.3}) r {:.3}, support {:.2}",
            c.x, c.y, c.radius, found.support
        );
        // The bounds: the centre within 0.5 px, the radius within 0.5%.
        assert!((c.x - cx).hypot(c.y - cy) < 0.5, "centre {c:?}");
        assert!((c.radius / r - 1.0).abs() < 0.005, "radius {c:?}");
    }
}

#[test]
fn a_photo_without_a_ball_or_with_two_is_refused() {
    let Some(probe) = probe() else { return };
    let wall = HdrImage::from_fn(320, 240, |x, y| {
        let t = 0.35 + 0.12 * ((x as f32 * 0.21).sin() * (y as f32 * 0.17).cos()) + 0.08 * hash(x, y);
        [t; 3]
    });
    assert_eq!(find_ball(&wall, "wall").unwrap_err().kind(), ErrorKind::NotFound);
    let one = ball_photo(&probe, (640, 320), (160.0, 160.0, 70.0));
    let other = ball_photo(&probe, (640, 320), (480.0, 160.0, 70.0));
    let two = HdrImage::from_fn(640, 320, |x, y| if x < 320 { one.get(x, y) } else { other.get(x, y) });
    let e = find_ball(&two, "two").unwrap_err();
    assert!(e.kind() == ErrorKind::NotFound && e.detail().contains("two circles"), "{e}");
}

/// A mirror-ball photo of `probe` from a camera at `yaw` degrees, with the photographer
/// (dark) covering the ball's centre and a dark blob toward each of `blobs`.
fn view(probe: &Probe, yaw: f32, blobs: &[Vec3]) -> HdrImage {
    let n = 256;
    let ball = probe.resample(Mapping::MirrorBall, n, n, Rotation::yaw_degrees(yaw)).unwrap();
    let world_from_view = Rotation::yaw_degrees(yaw);
    let geometry = *ball.geometry();
    HdrImage::from_fn(n, n, |x, y| {
        let (a, b) = ((x as f32 + 0.5) / n as f32 * 2.0 - 1.0, 1.0 - (y as f32 + 0.5) / n as f32 * 2.0);
        let Some(d) = geometry.pixel_direction(x, y) else { return [0.0; 3] };
        let world = world_from_view.apply(d.vec());
        // The photographer: the middle 12% of the ball's radius.
        if a * a + b * b < 0.12 * 0.12 || blobs.iter().any(|t| world.dot(*t) > 0.985) {
            return [0.02; 3];
        }
        ball.image().get(x, y)
    })
}

/// Solid-angle weighted mean relative luminance error of `estimate` against `truth` over the
/// directions `inside` picks.
fn region_error(
    truth: &Probe,
    estimate: &dyn Fn(Direction) -> [f32; 3],
    inside: &dyn Fn(Vec3) -> bool,
) -> f64 {
    let (mut sum, mut weight) = (0.0, 0.0);
    let g = truth.geometry();
    for y in 0..g.height() {
        for x in 0..g.width() {
            let Some(d) = g.pixel_direction(x, y) else { continue };
            if !inside(d.vec()) {
                continue;
            }
            let (t, e) = (luminance(truth.radiance(d)), luminance(estimate(d)));
            let w = g.solid_angle(x, y);
            sum += w * f64::from((e - t).abs() / t.max(1e-3));
            weight += w;
        }
    }
    sum / weight
}

#[test]
fn two_views_merge_better_than_either_where_the_other_sees_badly() {
    let Some(truth) = probe() else { return };
    let person = Vec3::new(1.0, 0.3, 1.0).normalize();
    let (a, b) = (view(&truth, 0.0, &[]), view(&truth, 90.0, &[person]));
    let merged = merge_balls(&a, &b, 90.0, &BallsOptions { width: 512, ..BallsOptions::default() }).unwrap();
    let view_a = Probe::new(a, Mapping::MirrorBall, Rotation::IDENTITY).unwrap();
    let view_b = Probe::new(b, Mapping::MirrorBall, Rotation::yaw_degrees(90.0)).unwrap();
    // Where each view sees badly: behind its ball (n·v < 0.5) and about its camera.
    let bad = |camera: Vec3| move |d: Vec3| d.dot(camera) < -0.5 || d.dot(camera) > 0.95;
    let (bad_a, bad_b) = (bad(Vec3::Z), bad(Vec3::X));
    let (m, va, vb) = (|d| merged.probe.radiance(d), |d| view_a.radiance(d), |d| view_b.radiance(d));
    let errors = [
        (region_error(&truth, &m, &bad_a), region_error(&truth, &va, &bad_a)),
        (region_error(&truth, &m, &bad_b), region_error(&truth, &vb, &bad_b)),
    ];
    eprintln!(
        "where A sees badly: merged {:.4}, A {:.4}; where B does: merged {:.4}, B {:.4}",
        errors[0].0, errors[0].1, errors[1].0, errors[1].1
    );
    for (m, alone) in errors {
        // Measured: 0.56 and 0.43 of the lone view's error.
        assert!(m < 0.7 * alone, "merged {m} against one view's {alone}");
    }
    // The person in view B alone is where the views disagree.
    let toward = Vec3::from_array(merged.disagreement.toward.expect("a disagreement"));
    // Measured: 23° from the person, over 2.6% of the sphere (the person covers 0.75%; sharp
    // edges that the two resamplings blur differently make the rest).
    assert!(toward.dot(person) > 0.87, "disagreement toward {toward:?}");
    assert!(merged.disagreement.share < 0.04, "{:?}", merged.disagreement);
}

#[test]
fn the_angle_between_views_is_refined_to_where_they_agree() {
    let Some(truth) = probe() else { return };
    let (a, b) = (view(&truth, 0.0, &[]), view(&truth, 83.0, &[]));
    let options = BallsOptions { width: 256, refine: 12.0, ..BallsOptions::default() };
    let merged = merge_balls(&a, &b, 90.0, &options).unwrap();
    assert!((merged.angle - 83.0).abs() < 0.5, "refined to {}", merged.angle);
    assert!(!merged.at_search_edge);
    // Searched too narrowly: the best angle in reach is the search's end, and says so.
    let merged = merge_balls(&a, &b, 60.0, &BallsOptions { refine: 10.0, ..options }).unwrap();
    assert!(merged.at_search_edge && (merged.angle - 70.0).abs() < 0.5, "refined to {}", merged.angle);
    // Views 30° apart, closer than the cones' 40°: the search stops at 40°, and says so.
    let near = view(&truth, 30.0, &[]);
    let merged = merge_balls(&a, &near, 60.0, &BallsOptions { refine: 30.0, ..options }).unwrap();
    assert!(merged.at_search_edge && (40.0..40.5).contains(&merged.angle), "refined to {}", merged.angle);
}

#[test]
fn views_closer_than_the_camera_cones_are_refused_whatever_the_turn() {
    let ball = HdrImage::filled(32, 32, [1.0; 3]);
    let options = BallsOptions { width: 64, ..BallsOptions::default() };
    // Each turn is the separation named, the long way round or not; the cones need 40°.
    for (angle, separation) in
        [(360.0, "0.0"), (350.0, "10.0"), (-350.0, "10.0"), (735.0, "15.0"), (30.0, "30.0")]
    {
        let e = merge_balls(&ball, &ball, angle, &options).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::InvalidParameter, "{angle}");
        assert!(e.detail().contains(&format!("they are {separation}° apart")), "{angle}: {e}");
    }
    for angle in [40.0, -320.0, 180.0, 400.0] {
        assert!(merge_balls(&ball, &ball, angle, &options).is_ok(), "{angle}");
    }
}
