//! Prefiltering speed. Run with `cargo bench -p relume-prefilter`.
//!
//! Targets (issue 3), on this 2-core machine: SH order 2 from a 1024×512 probe ≤ 5 ms; SH
//! projection of a 2048×1024 probe no slower than decoding that file; exact from the full
//! 1024×512 probe onto 64×32 ≤ 1 s, at level 2 ≤ 100 ms; auto at T = 0.01 on venice_sunset_1k.hdr
//! ≤ 100 ms in all (load, choice and a 64×32 bake).

use std::path::PathBuf;

use relume_prefilter::{Irradiance, Method, Window, auto, bake, build, metrics::fibonacci, sh};
use relume_probe::io::{self, ReadOptions, WriteOptions};
use relume_probe::{Mapping, Probe, Rotation};

fn main() {
    divan::main();
}

fn venice_path() -> Option<PathBuf> {
    relume_testkit::shared("probes/polyhaven_1k/venice_sunset_1k.hdr")
}

fn venice() -> Option<Probe> {
    let loaded = io::read_image(&venice_path()?, &ReadOptions::default()).ok()?;
    Probe::new(loaded.image, Mapping::LatLong, Rotation::IDENTITY).ok()
}

/// Venice upsampled to 2048×1024 and written as .hdr, for the decode-versus-projection pair.
fn big_hdr() -> Option<(PathBuf, Probe)> {
    let big = venice()?.resample(Mapping::LatLong, 2048, 1024, Rotation::IDENTITY).ok()?;
    let path = std::env::temp_dir().join(format!("relume-bench-{}-2k.hdr", std::process::id()));
    io::write_image(&path, big.image(), &WriteOptions::default()).ok()?;
    Some((path, big))
}

#[divan::bench]
fn sh2_from_1024x512(b: divan::Bencher) {
    let Some(p) = venice() else { return };
    b.bench(|| sh::project_probe(divan::black_box(&p), 2).unwrap());
}

#[divan::bench]
fn sh2_from_2048x1024(b: divan::Bencher) {
    let Some((_, p)) = big_hdr() else { return };
    b.bench(|| sh::project_probe(divan::black_box(&p), 2).unwrap());
}

#[divan::bench]
fn decode_2048x1024_hdr(b: divan::Bencher) {
    let Some((path, _)) = big_hdr() else { return };
    let bytes = std::fs::read(&path).unwrap();
    b.bench(|| io::decode_image(divan::black_box(&bytes), "bench", &ReadOptions::default()).unwrap());
}

#[divan::bench(args = [0, 2])]
fn exact_onto_64x32(b: divan::Bencher, level: u32) {
    let Some(p) = venice() else { return };
    b.bench(|| {
        let e = build(&p, &Method::Exact { level }).unwrap();
        bake(e.as_ref(), Mapping::LatLong, 64, 32).unwrap()
    });
}

#[divan::bench]
fn auto_venice_t001_in_all(b: divan::Bencher) {
    let Some(path) = venice_path() else { return };
    let validation = fibonacci(256);
    b.bench(|| {
        let loaded = io::read_image(&path, &ReadOptions::default()).unwrap();
        let p = Probe::new(loaded.image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
        let choice = auto::choose(&p, 0.01, &validation, 64 * 32).unwrap();
        assert!(choice.meets_tolerance);
        bake(choice.irradiance.as_ref(), Mapping::LatLong, 64, 32).unwrap()
    });
}

#[divan::bench]
fn sh8_hann_from_1024x512(b: divan::Bencher) {
    let Some(p) = venice() else { return };
    b.bench(|| build(divan::black_box(&p), &Method::Sh { order: 8, window: Window::Hann }).unwrap());
}

/// The pieces of the error reference that `--method sh` builds (issue 17: the reference should
/// cost no more than a fifth of the prefilter stage): the split into sources and remainder, the
/// remainder's exact quadrature, and its evaluation on the 256 validation normals.
#[divan::bench]
fn reference_split_1024x512(b: divan::Bencher) {
    let Some(p) = venice() else { return };
    b.bench(|| relume_prefilter::split(divan::black_box(&p), &Default::default()).unwrap());
}

#[divan::bench]
fn reference_remainder_1024x512(b: divan::Bencher) {
    let Some(p) = venice() else { return };
    let split = relume_prefilter::split(&p, &Default::default()).unwrap();
    let remainder = split.remainder(&p).unwrap();
    let level = auto::reference_level(&p);
    b.bench(|| relume_prefilter::ExactIrradiance::new(divan::black_box(&remainder), level).unwrap());
}

/// The remainder's evaluator made from cells already read, as the reference makes it: each 8 × 8
/// tile's cells gathered, and its cone and moment found.
#[divan::bench]
fn exact_from_cells_1024x512(b: divan::Bencher) {
    let Some(p) = venice() else { return };
    let cells = relume_prefilter::samples::Cells::from_probe(&p, auto::reference_level(&p)).unwrap();
    b.bench(|| relume_prefilter::ExactIrradiance::from_cells(divan::black_box(&cells)));
}

#[divan::bench]
fn reference_whole_1024x512(b: divan::Bencher) {
    let Some(p) = venice() else { return };
    let validation = fibonacci(256);
    b.bench(|| auto::reference(divan::black_box(&p)).unwrap().eval_batch(&validation));
}

/// A studio's compact lights, split into sub-pixels, crowd a few cube cells: baking the hybrid
/// that auto picks for pmndrs studio onto the default 128×64 output (issue 17).
#[divan::bench]
fn hybrid_bake_studio_128x64(b: divan::Bencher) {
    let Some(path) = relume_testkit::shared("probes/pmndrs_512/studio.exr") else { return };
    let loaded = io::read_image(&path, &ReadOptions::default()).unwrap();
    let p = Probe::new(loaded.image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let method = Method::Hybrid(relume_prefilter::HybridParams {
        remainder: relume_prefilter::Remainder::Exact(2),
        ..Default::default()
    });
    let hybrid = build(&p, &method).unwrap();
    b.bench(|| bake(divan::black_box(hybrid.as_ref()), Mapping::LatLong, 128, 64).unwrap());
}
