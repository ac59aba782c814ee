//! auto's error estimate is never optimistic: on every texel centre of a 128 × 64 lat-long of
//! normals, the method it chose stays within the tolerance of the truth, on generated hard cases
//! and on the shared probes. The truth is exact quadrature over the probe with each pixel split
//! into `split × split` equal parts: a pixel the horizon cuts is then clipped at that finer
//! resolution, where quadrature over whole pixels clips it whole and is off by a good part of a
//! one-pixel sun.

use relume_prefilter::metrics::{compare, fibonacci};
use relume_prefilter::{ExactIrradiance, Irradiance, auto};
use relume_probe::{Direction, Geometry, HdrImage, Mapping, Probe, Rotation, io};

const TOLERANCE: f64 = 0.01;

/// Every texel centre of a 128 × 64 lat-long: the default irradiance map's normals.
fn dense_grid() -> Vec<Direction> {
    let g = Geometry::new(Mapping::LatLong, 128, 64).unwrap();
    (0..64).flat_map(|y| (0..128).map(move |x| (x, y))).filter_map(|(x, y)| g.pixel_direction(x, y)).collect()
}

/// `probe` with each pixel repeated `split × split` times.
fn split_pixels(probe: &Probe, split: usize) -> Probe {
    let image = probe.image();
    let fine = HdrImage::from_fn(image.width() * split, image.height() * split, |x, y| {
        image.get(x / split, y / split)
    });
    Probe::new(fine, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

/// auto's measured max error on the dense grid against the truth.
fn dense_error(probe: &Probe, split: usize) -> (f64, f64, String) {
    let grid = dense_grid();
    let choice = auto::choose(probe, TOLERANCE, &fibonacci(256), grid.len()).unwrap();
    let truth = ExactIrradiance::new(&split_pixels(probe, split), 0).unwrap().eval_batch(&grid);
    let measured = compare(&choice.irradiance.eval_batch(&grid), &truth);
    (choice.chosen.error.rel_max, measured.rel_max, choice.chosen.method.label())
}

fn check(name: &str, probe: &Probe, split: usize) {
    let (estimated, measured, label) = dense_error(probe, split);
    eprintln!("{name}: {label}, estimated {estimated:.4}, measured {measured:.4} on the dense grid");
    assert!(measured <= TOLERANCE, "{name}: {label} estimated {estimated:.4}, measured {measured:.4}");
}

fn latlong(w: usize, f: impl Fn(Direction) -> [f32; 3]) -> Probe {
    let g = Geometry::new(Mapping::LatLong, w, w / 2).unwrap();
    let img = HdrImage::from_fn(w, w / 2, |x, y| f(g.pixel_direction(x, y).unwrap()));
    Probe::new(img, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

/// A blue-to-white sky over dark ground.
fn sky(d: Direction) -> [f32; 3] {
    let up = d.y().max(0.0);
    [0.3 + 0.5 * up, 0.4 + 0.6 * up, 0.6 + 0.8 * up].map(|c| if d.y() < 0.0 { 0.1 * c } else { c })
}

/// The sky with one pixel `gain` times brighter than the sky's brightest, at `sun`.
fn one_pixel_sun(sun: Direction, gain: f32) -> Probe {
    let probe = latlong(256, sky);
    let (x, y) = probe.geometry().pixel_of(sun);
    let mut image = probe.image().clone();
    image.set(x, y, [gain * 1.4; 3]);
    Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

fn dir(x: f32, y: f32, z: f32) -> Direction {
    Direction::new(glam::Vec3::new(x, y, z)).unwrap()
}

#[test]
fn a_one_pixel_sun() {
    check("one-pixel sun", &one_pixel_sun(dir(0.4, 0.6, 0.5), 2e4), 4);
}

#[test]
fn a_sun_on_the_seam() {
    // OpenEXR's lat-long is centred on +Z: its seam, u = 0 and 1, looks toward −Z.
    check("sun on the seam", &one_pixel_sun(dir(0.0, 0.3, -1.0), 2e4), 4);
}

#[test]
fn a_sun_at_the_pole() {
    check("sun at the pole", &one_pixel_sun(Direction::Y, 2e4), 4);
}

#[test]
fn a_studio_with_three_small_lights() {
    let lights = [(dir(1.0, 0.8, 0.3), 300.0), (dir(-0.8, 0.5, 0.6), 150.0), (dir(0.1, 0.9, -0.9), 80.0)];
    let probe = latlong(256, |d| {
        let wall = 0.02 + 0.01 * d.y().abs();
        let light: f32 =
            lights.iter().filter(|(l, _)| d.angle_to(*l) < 3f32.to_radians()).map(|(_, p)| p).sum();
        [wall + light; 3]
    });
    check("studio of three lights", &probe, 4);
}

#[test]
fn the_shared_probes() {
    let Some(dir) = relume_testkit::shared("probes/pmndrs_512") else { return };
    let mut paths: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().map(|e| e.path()).collect();
    paths.retain(|p| p.extension().is_some_and(|e| e == "exr"));
    paths.sort();
    assert!(!paths.is_empty());
    for path in paths {
        let image = io::read_image(&path, &Default::default()).unwrap().image;
        let probe = Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
        check(&path.file_name().unwrap().to_string_lossy(), &probe, 2);
    }
}

/// A cube whose face the coarser levels do not divide (6 and 33 texels): auto leaves out the
/// candidates it cannot read there, where it stopped at the first with "the cube face size 6
/// is not a multiple of 4".
#[test]
fn a_cube_face_no_coarser_level_divides() {
    for face in [6, 33] {
        let g = Geometry::new(Mapping::CubeStrip, face, 6 * face).unwrap();
        let image = HdrImage::from_fn(face, 6 * face, |x, y| sky(g.pixel_direction(x, y).unwrap()));
        let probe = Probe::new(image, Mapping::CubeStrip, Rotation::IDENTITY).unwrap();
        let grid = dense_grid();
        let choice = auto::choose(&probe, TOLERANCE, &fibonacci(256), grid.len()).unwrap();
        let truth = ExactIrradiance::new(&probe, 0).unwrap().eval_batch(&grid);
        let measured = compare(&choice.irradiance.eval_batch(&grid), &truth).rel_max;
        let label = choice.chosen.method.label();
        assert!(measured <= TOLERANCE, "face {face}: {label} measured {measured:.4}");
    }
}
