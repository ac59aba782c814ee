//! Albedo solving speed: the library pipeline from files to a filled, dilated diffuse map. Run
//! with `cargo bench -p relume-albedo`; it needs `../shared/data` and skips without it.
//!
//! Targets (issue 5), on this 2-core machine: Spot with a 1024² texture at `auto`, T = 0.01,
//! ≤ 300 ms as a whole process; a 4096² texture ≤ 3 s.

use std::path::Path;

use relume_albedo::{Captured, Fill, SolveOptions, dilate_gutter, fill, solve};
use relume_prefilter::auto;
use relume_probe::io::{ReadOptions, read_image};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use relume_raster::{LoadOptions, RasterOptions, UvRange, load, rasterize};

fn main() {
    divan::main();
}

use relume_testkit::shared;

/// Everything `relume delight` does between parsing its arguments and writing its outputs.
fn pipeline(mesh: &Path, probe: &Path, radiance: Option<&Path>, size: usize) {
    let mesh = load(mesh, &LoadOptions::default()).unwrap();
    let probe = Probe::new(
        read_image(probe, &ReadOptions::default()).unwrap().image,
        Mapping::LatLong,
        Rotation::IDENTITY,
    )
    .unwrap();
    let texture = match radiance {
        Some(p) => read_image(p, &ReadOptions::default()).unwrap().image,
        None => HdrImage::filled(size, size, [0.3; 3]),
    };
    let raster = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: UvRange::Wrap, ..RasterOptions::new(size, size) },
    )
    .unwrap();
    let normals: Vec<Direction> = (0..raster.texels())
        .filter(|&i| raster.is_covered(i))
        .filter_map(|i| Direction::new(glam::Vec3::from(raster.normal[i])))
        .collect();
    let step = normals.len().div_ceil(1024).max(1);
    let validation: Vec<Direction> = normals.iter().step_by(step).copied().collect();
    let choice = auto::choose(&probe, 0.01, &validation, normals.len()).unwrap();
    let captured = Captured { radiance: &texture, emission: None, clipped: None };
    let mut solution =
        solve(raster.clone(), &captured, choice.irradiance.as_ref(), &probe, &SolveOptions::default())
            .unwrap();
    fill(&mut solution, Fill::PushPull);
    dilate_gutter(&mut solution, 8);
    divan::black_box(solution);
}

#[divan::bench(sample_count = 5)]
fn spot_1024_auto(b: divan::Bencher) {
    let (Some(mesh), Some(probe), Some(texture)) = (
        shared("meshes/spot/spot_triangulated.obj"),
        shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr"),
        shared("meshes/spot/spot_texture.png"),
    ) else {
        return;
    };
    b.bench(|| pipeline(&mesh, &probe, Some(&texture), 1024));
}

#[divan::bench(sample_count = 2)]
fn spot_4096_auto(b: divan::Bencher) {
    let (Some(mesh), Some(probe)) =
        (shared("meshes/spot/spot_triangulated.obj"), shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr"))
    else {
        return;
    };
    b.bench(|| pipeline(&mesh, &probe, None, 4096));
}
