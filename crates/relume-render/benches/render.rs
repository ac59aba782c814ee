//! Relighting speed. Run with `cargo bench -p relume-render`; it needs `../shared/data` and
//! skips without it.
//!
//! Targets (issue 6), on this 2-core machine: Spot at 1024 × 1024 with 4 spp ≤ 300 ms;
//! texture-space relighting of a 2048² map ≤ 200 ms.

use relume_prefilter::{Irradiance, auto};
use relume_probe::io::{ReadOptions, read_image};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use relume_raster::{LoadOptions, Mesh, RasterOptions, UvRange, load, rasterize};
use relume_render::{Background, Camera, MipMap, RenderOptions, Surface, relight_texture, render};

fn main() {
    divan::main();
}

use relume_testkit::shared;

/// Spot, the Venice probe, and `auto`'s irradiance for Spot's normals.
fn scene() -> Option<(Mesh, Probe, Box<dyn Irradiance>, HdrImage)> {
    let mesh = load(&shared("meshes/spot/spot_triangulated.obj")?, &LoadOptions::default()).ok()?;
    let image =
        read_image(&shared("probes/polyhaven_1k/venice_sunset_1k.hdr")?, &ReadOptions::default()).ok()?;
    let probe = Probe::new(image.image, Mapping::LatLong, Rotation::IDENTITY).ok()?;
    let normals: Vec<Direction> = mesh.normals.iter().filter_map(|n| Direction::new(*n)).collect();
    let irradiance = auto::choose(&probe, 0.01, &normals, 1 << 21).ok()?.irradiance;
    let texture = read_image(&shared("meshes/spot/spot_texture.png")?, &ReadOptions::default()).ok()?.image;
    Some((mesh, probe, irradiance, texture))
}

#[divan::bench(sample_count = 10)]
fn spot_camera_1024_4spp(b: divan::Bencher) {
    let Some((mesh, probe, irradiance, texture)) = scene() else { return };
    let albedo = MipMap::new(&texture);
    let camera =
        Camera::look_at(glam::Vec3::new(1.6, 0.7, 2.2), glam::Vec3::ZERO, glam::Vec3::Y, 35.0).unwrap();
    let options = RenderOptions { width: 1024, height: 1024, spp: 4, background: Background::Probe };
    let surface = Surface::Relit { albedo: &albedo, irradiance: irradiance.as_ref() };
    b.bench(|| render(&mesh, &camera, &surface, &probe, &options).unwrap());
}

#[divan::bench(sample_count = 10)]
fn spot_relight_texture_2048(b: divan::Bencher) {
    let Some((mesh, _, irradiance, _)) = scene() else { return };
    let raster = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: UvRange::Wrap, ..RasterOptions::new(2048, 2048) },
    )
    .unwrap();
    let albedo = HdrImage::filled(2048, 2048, [0.5; 3]);
    b.bench(|| relight_texture(&raster, &albedo, None, (irradiance.as_ref(), None, None), 8).unwrap());
}
