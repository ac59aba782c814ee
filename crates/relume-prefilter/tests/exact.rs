//! Exact quadrature against its definition, Σ L_i max(0, n·V_i) / π, summed directly in f64.
//! The evaluator groups sources into buckets and skips or shortcuts whole buckets; whatever the
//! grouping, every source must count exactly once.

use proptest::prelude::*;
use relume_prefilter::metrics::fibonacci;
use relume_prefilter::samples::PixelSource;
use relume_prefilter::{ExactIrradiance, Irradiance};
use relume_probe::Direction;

/// A point of the sphere from two numbers in [0, 1).
fn on_sphere(u: f64, v: f64) -> glam::DVec3 {
    let z = 1.0 - 2.0 * u;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f64::consts::TAU * v;
    glam::DVec3::new(r * phi.cos(), r * phi.sin(), z)
}

/// `count` sources within `radius` radians of `centre`, each of solid angle `omega`, with a
/// radiance that varies from source to source, and a sparse sky of 1000 sources around them.
fn cluster(centre: glam::DVec3, radius: f64, count: usize, omega: f64) -> PixelSource {
    let (a, b) = centre.any_orthonormal_pair();
    let mut out = PixelSource::default();
    let mut push = |d: glam::DVec3, omega: f64, l: [f32; 3]| {
        let v = (d * omega).as_vec3();
        out.direction.push(d.as_vec3().to_array());
        out.solid_angle.push(omega as f32);
        for c in 0..3 {
            out.vector[c].push(v[c]);
        }
        out.radiance.push(l);
    };
    // A sunflower spiral fills the disc evenly.
    for i in 0..count {
        let r = radius * ((i as f64 + 0.5) / count as f64).sqrt();
        let t = i as f64 * 2.399_963;
        let d = (centre + r * (t.cos() * a + t.sin() * b)).normalize();
        push(d, omega, [500.0 + (i % 7) as f32, 400.0, 300.0 + (i % 3) as f32]);
    }
    for i in 0..1000 {
        let d = on_sphere((i as f64 + 0.5) / 1000.0, (i as f64 * 0.618_034).fract());
        push(d, 4.0 * std::f64::consts::PI / 1000.0, [0.5, 0.6 + d.y as f32 * 0.1, 0.7]);
    }
    out
}

fn direct(source: &PixelSource, n: Direction) -> [f64; 3] {
    let n = n.vec().as_dvec3();
    let mut e = [0.0f64; 3];
    for i in 0..source.len() {
        let v = glam::DVec3::new(
            source.vector[0][i] as f64,
            source.vector[1][i] as f64,
            source.vector[2][i] as f64,
        );
        let cos = n.dot(v).max(0.0);
        for c in 0..3 {
            e[c] += source.radiance[i][c] as f64 * cos;
        }
    }
    e.map(|x| x / std::f64::consts::PI)
}

/// Fibonacci normals, and normals on the cluster's terminator and 1° either side of it, where
/// the horizon cuts the cluster's buckets.
fn normals(centre: glam::DVec3) -> Vec<Direction> {
    let (a, b) = centre.any_orthonormal_pair();
    let mut out = fibonacci(64);
    for k in 0..48 {
        let t = std::f64::consts::TAU * k as f64 / 48.0;
        for tilt in [-1.0f64, 0.0, 1.0] {
            let n = (t.cos() * a + t.sin() * b) * tilt.to_radians().cos() + centre * tilt.to_radians().sin();
            out.push(Direction::new(n.as_vec3()).unwrap());
        }
    }
    out
}

/// The first normal where `exact` is further than 2e-5 (relative) from the direct sum over
/// `source`, described.
fn first_miss(exact: &ExactIrradiance, source: &PixelSource, normals: &[Direction]) -> Option<String> {
    normals.iter().find_map(|&n| {
        let (want, got) = (direct(source, n), exact.eval(n));
        (0..3)
            .find(|&c| (got[c] as f64 - want[c]).abs() > 2e-5 * want[c].abs().max(1e-3))
            .map(|c| format!("n {:?} channel {c}: {} against {}", n.vec(), got[c], want[c]))
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn a_crowded_cluster_counts_every_source_once(
        u in 0.0f64..1.0,
        v in 0.0f64..1.0,
        radius_degrees in 0.3f64..12.0,
        count in 300usize..6000,
    ) {
        let centre = on_sphere(u, v);
        let radius = radius_degrees.to_radians();
        // The cluster's total solid angle is its disc's.
        let omega = std::f64::consts::PI * radius * radius / count as f64;
        let source = cluster(centre, radius, count, omega);
        let exact = ExactIrradiance::from_source(source.clone());
        if let Some(miss) = first_miss(&exact, &source, &normals(centre)) {
            prop_assert!(false, "{miss}");
        }
    }
}

/// A lat-long sky with a sun of `radius` radians about `sun`, `w` pixels wide.
fn sky_with_sun(w: usize, sun: glam::DVec3, radius: f64) -> relume_probe::Probe {
    use relume_probe::{Geometry, HdrImage, Mapping, Probe, Rotation};
    let g = Geometry::new(Mapping::LatLong, w, w / 2).unwrap();
    let image = HdrImage::from_fn(w, w / 2, |x, y| {
        let d = g.pixel_direction(x, y).unwrap().vec().as_dvec3();
        let s = if d.angle_between(sun) < radius { 3000.0 } else { 0.0 };
        [0.3 + 0.7 * d.y.max(0.0) as f32 + s, 0.4 + s, 0.5 + 0.2 * d.x.abs() as f32 + s]
    });
    Probe::new(image, Mapping::LatLong, Rotation::euler_xyz_degrees(5.0, 30.0, 0.0)).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    /// A lat-long's cells are bucketed by tiles of their grid rather than by direction; the
    /// sum is still over every cell once.
    #[test]
    fn a_latlong_s_cells_count_every_cell_once(
        u in 0.0f64..1.0,
        v in 0.0f64..1.0,
        radius_degrees in 0.5f64..6.0,
        level in 0u32..4,
    ) {
        let sun = on_sphere(u, v);
        let probe = sky_with_sun(256, sun, radius_degrees.to_radians());
        let cells = relume_prefilter::samples::Cells::from_probe(&probe, level).unwrap();
        let exact = ExactIrradiance::from_cells(&cells);
        let world_sun = probe.world_from_probe().matrix().as_dmat3() * sun;
        if let Some(miss) = first_miss(&exact, cells.source(), &normals(world_sun)) {
            prop_assert!(false, "level {level}: {miss}");
        }
    }
}

/// The remainder read from the probe's cells with the changed ones replaced is the one read
/// from a changed copy of them, bit for bit, on a lat-long and on a mirror ball.
#[test]
fn changed_cells_are_the_cells_with_changes() {
    use relume_prefilter::samples::Cells;
    let latlong = sky_with_sun(128, glam::DVec3::new(0.3, 0.8, -0.5).normalize(), 0.08);
    let ball = {
        let g = relume_probe::Geometry::new(relume_probe::Mapping::MirrorBall, 96, 96).unwrap();
        let image = relume_probe::HdrImage::from_fn(96, 96, |x, y| match g.pixel_direction(x, y) {
            Some(d) if d.vec().y > 0.95 => [4000.0; 3],
            Some(d) => [0.2 + 0.3 * d.vec().x.abs(), 0.4, 0.5],
            None => [0.0; 3],
        });
        relume_probe::Probe::new(image, relume_probe::Mapping::MirrorBall, relume_probe::Rotation::IDENTITY)
            .unwrap()
    };
    for probe in [latlong, ball] {
        let split = relume_prefilter::split(&probe, &Default::default()).unwrap();
        assert!(!split.changes.is_empty(), "the sun is taken out");
        for level in [0, 2] {
            let cells = Cells::from_probe(&probe, level).unwrap();
            let copied = ExactIrradiance::from_cells(&cells.with_changes(&probe, &split.changes).unwrap());
            let changed = cells.changed(&probe, &split.changes).unwrap();
            let read = ExactIrradiance::from_changed_cells(&cells, &changed);
            let whole = ExactIrradiance::from_cells(&cells);
            let n = fibonacci(64);
            assert_eq!(copied.eval_batch(&n), read.eval_batch(&n), "level {level}");
            assert_ne!(whole.eval_batch(&n), read.eval_batch(&n), "level {level}: the changes count");
        }
    }
}
