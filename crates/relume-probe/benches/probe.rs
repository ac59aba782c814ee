//! Decode and conversion speed. Run with `cargo bench -p relume-probe`.
//!
//! Targets (issue 2), as ratios measured in one run: relume's decode ≤ 1.5× the raw `image`/`exr`
//! decode of the same file; lat-long 1024×512 → cube 256² and → mirror ball 512² ≤ 30 ms each.

use relume_probe::io::{self, ReadOptions};
use relume_probe::{HdrImage, Mapping, Probe, Rotation};

fn main() {
    divan::main();
}

use relume_testkit::shared;

const HDR: &str = "probes/polyhaven_1k/venice_sunset_1k.hdr";
const EXR: &str = "probes/openexr_kerner/KernerEnvLatLong.exr";

#[divan::bench]
fn decode_hdr_relume(b: divan::Bencher) {
    let Some(path) = shared(HDR) else { return };
    let bytes = std::fs::read(&path).unwrap();
    b.bench(|| io::decode_image(divan::black_box(&bytes), "bench", &ReadOptions::default()).unwrap());
}

#[divan::bench]
fn decode_hdr_image_crate(b: divan::Bencher) {
    let Some(path) = shared(HDR) else { return };
    let bytes = std::fs::read(&path).unwrap();
    b.bench(|| {
        image::load_from_memory_with_format(divan::black_box(&bytes), image::ImageFormat::Hdr)
            .unwrap()
            .into_rgb32f()
    });
}

#[divan::bench]
fn decode_exr_relume(b: divan::Bencher) {
    let Some(path) = shared(EXR) else { return };
    let bytes = std::fs::read(&path).unwrap();
    b.bench(|| io::decode_image(divan::black_box(&bytes), "bench", &ReadOptions::default()).unwrap());
}

#[divan::bench]
fn decode_exr_raw(b: divan::Bencher) {
    use exr::prelude::*;
    let Some(path) = shared(EXR) else { return };
    let bytes = std::fs::read(&path).unwrap();
    b.bench(|| {
        read()
            .no_deep_data()
            .largest_resolution_level()
            .rgb_channels(
                |res, _| vec![[0f32; 3]; res.width() * res.height()],
                |v: &mut Vec<[f32; 3]>, p, (r, g, bl): (f32, f32, f32)| v[p.y() * 1024 + p.x()] = [r, g, bl],
            )
            .first_valid_layer()
            .all_attributes()
            .from_buffered(std::io::Cursor::new(divan::black_box(&bytes)))
            .unwrap()
    });
}

fn sky() -> Probe {
    let img = HdrImage::from_fn(1024, 512, |x, y| [x as f32 * 0.01, y as f32 * 0.02, 1.0]);
    Probe::new(img, Mapping::LatLong, Rotation::IDENTITY).unwrap()
}

#[divan::bench]
fn latlong_1024_to_cube_256(b: divan::Bencher) {
    let p = sky();
    b.bench(|| p.resample(Mapping::CubeStrip, 256, 1536, Rotation::IDENTITY).unwrap());
}

#[divan::bench]
fn latlong_1024_to_mirrorball_512(b: divan::Bencher) {
    let p = sky();
    b.bench(|| p.resample(Mapping::MirrorBall, 512, 512, Rotation::IDENTITY).unwrap());
}
