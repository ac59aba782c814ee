//! Decode and conversion speed. Run with `cargo bench -p relume-probe`.
//!
//! Targets (issue 2), as ratios measured in one run: relume's decode ≤ 1.5× the raw `image`/`exr`
//! decode of the same file; lat-long 1024×512 → cube 256² and → mirror ball 512² ≤ 30 ms each.
//! Issue 17: reading a 4096² float EXR and writing it as half each ≤ 1.3× the `exr` crate's own
//! time for the same file (`exr_4096_*`).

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
    let Some(path) = shared(EXR) else { return };
    let bytes = std::fs::read(&path).unwrap();
    b.bench(|| exr_crate_rgb(divan::black_box(&bytes)));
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

/// A smooth 4096² sky with some texture, as RGB floats.
fn big_image() -> HdrImage {
    HdrImage::from_fn(4096, 4096, |x, y| {
        let (u, v) = (x as f32 / 4096.0, y as f32 / 4096.0);
        [0.2 + u, 0.5 + 0.3 * (20.0 * v).sin(), 1.0 + 0.001 * ((x * 7 + y * 13) % 97) as f32]
    })
}

/// The same image written by the exr crate as ZIP16 float scanlines: the file both readers
/// read.
fn big_exr() -> &'static [u8] {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(|| {
        let image = big_image();
        let mut out = std::io::Cursor::new(Vec::new());
        raw_write(&image, |c| c, &mut out);
        out.into_inner()
    })
}

/// The exr crate writing `image` as ZIP16 scanlines, each sample converted by `convert`.
fn raw_write<T: exr::prelude::IntoSample>(
    image: &HdrImage,
    convert: impl Fn(f32) -> T + Sync,
    out: &mut (impl std::io::Write + std::io::Seek),
) {
    use exr::prelude::*;
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let v = image.get(p.x(), p.y());
        (convert(v[0]), convert(v[1]), convert(v[2]))
    });
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new((image.width(), image.height()), LayerAttributes::default(), encoding, channels);
    Image::from_layer(layer).write().to_buffered(out).unwrap();
}

#[divan::bench(sample_count = 5)]
fn exr_4096_read_float_relume(b: divan::Bencher) {
    let bytes = big_exr();
    b.bench(|| io::decode_image(divan::black_box(bytes), "bench", &ReadOptions::default()).unwrap());
}

#[divan::bench(sample_count = 5)]
fn exr_4096_read_float_exr_crate(b: divan::Bencher) {
    let bytes = big_exr();
    b.bench(|| exr_crate_rgb(divan::black_box(bytes)));
}

/// The `exr` crate's own read of an RGB file into interleaved pixels, the comparator.
fn exr_crate_rgb(bytes: &[u8]) -> Vec<[f32; 3]> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |res, _| (res.width(), vec![[0f32; 3]; res.width() * res.height()]),
            |(w, v): &mut (usize, Vec<[f32; 3]>), p, (r, g, bl): (f32, f32, f32)| {
                v[p.y() * *w + p.x()] = [r, g, bl]
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .unwrap();
    image.layer_data.channel_data.pixels.1
}

/// relume's whole write to a file: its checks, the encoding, then the temporary file synced
/// and renamed.
#[divan::bench(sample_count = 5)]
fn exr_4096_write_half_relume(b: divan::Bencher) {
    let image = big_image();
    let path = std::env::temp_dir().join(format!("relume-bench-{}.exr", std::process::id()));
    let options = io::WriteOptions { pixel_type: io::PixelType::F16, ..Default::default() };
    b.bench(|| io::write_image(&path, divan::black_box(&image), &options).unwrap());
    let _ = std::fs::remove_file(&path);
}

/// relume's checks and encoding into memory, without the file.
#[divan::bench(sample_count = 5)]
fn exr_4096_encode_half_relume(b: divan::Bencher) {
    let image = big_image();
    b.bench(|| {
        let mut out = std::io::Cursor::new(Vec::new());
        io::exr::encode(divan::black_box(&image), (None, Default::default()), io::PixelType::F16, &mut out)
            .unwrap();
        out
    });
}

#[divan::bench(sample_count = 5)]
fn exr_4096_encode_half_exr_crate(b: divan::Bencher) {
    let image = big_image();
    b.bench(|| {
        let mut out = std::io::Cursor::new(Vec::new());
        raw_write(divan::black_box(&image), exr::prelude::f16::from_f32, &mut out);
        out
    });
}

/// The exr crate writing the same file: the comparison for `exr_4096_write_half_relume`.
#[divan::bench(sample_count = 5)]
fn exr_4096_write_half_exr_crate(b: divan::Bencher) {
    let image = big_image();
    let path = std::env::temp_dir().join(format!("relume-bench-raw-{}.exr", std::process::id()));
    b.bench(|| {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        raw_write(divan::black_box(&image), exr::prelude::f16::from_f32, &mut out);
    });
    let _ = std::fs::remove_file(&path);
}

/// Bilinear lookups in a 32² cube strip, the size of the irradiance table delight and render
/// read once per texel or sample: a million directions spread over the sphere.
#[divan::bench(sample_count = 20)]
fn cube_32_lookups(b: divan::Bencher) {
    let n = 32;
    let pixels = (0..n * 6 * n).map(|k| [k as f32, (k % 7) as f32, 1.0]).collect();
    let probe =
        Probe::new(HdrImage::new(n, 6 * n, pixels).unwrap(), Mapping::CubeStrip, Rotation::IDENTITY).unwrap();
    // A Fibonacci lattice: every face, every part of it, edges included.
    let count = 1 << 20;
    let directions: Vec<relume_probe::Direction> = (0..count)
        .filter_map(|k| {
            let z = 1.0 - (2 * k + 1) as f32 / count as f32;
            let phi = k as f32 * 2.399_963;
            let r = (1.0 - z * z).max(0.0).sqrt();
            relume_probe::Direction::new(glam::Vec3::new(r * phi.cos(), z, r * phi.sin()))
        })
        .collect();
    b.bench(|| directions.iter().map(|d| probe.radiance(*d)[0]).sum::<f32>());
}
