//! UV rasterisation speed. Run with `cargo bench -p relume-raster`.
//!
//! Targets (issue 4), on this 2-core machine: Spot at 2048² ≤ 150 ms; a generated 1M-triangle
//! mesh at 4096² ≤ 2 s.

use glam::{Vec2, Vec3};
use relume_raster::{LoadOptions, Mesh, RasterOptions, UvRange, load, rasterize};

fn main() {
    divan::main();
}

fn spot() -> Option<Mesh> {
    load(&relume_testkit::shared("meshes/spot/spot_triangulated.obj")?, &LoadOptions::default()).ok()
}

/// A 708 × 708 grid of quads (1 002 528 triangles) over the unit square, gently curved.
fn million() -> Mesh {
    let n = 708;
    let mut m = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
            m.positions.push(Vec3::new(u, v, (u * 6.0).sin() * (v * 5.0).cos() * 0.1));
            m.uvs.push(Vec2::new(u, v));
            m.normals.push(Vec3::Z);
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = (j * (n + 1) + i) as u32;
            let (b, c, d) = (a + 1, a + n as u32 + 2, a + n as u32 + 1);
            m.triangles.push([a, b, c]);
            m.triangles.push([a, c, d]);
        }
    }
    m
}

#[divan::bench(sample_count = 10)]
fn spot_2048(b: divan::Bencher) {
    let Some(mesh) = spot() else { return };
    let options = RasterOptions { uv_range: UvRange::Wrap, ..RasterOptions::new(2048, 2048) };
    b.bench(|| rasterize(divan::black_box(&mesh), &options).unwrap());
}

#[divan::bench(sample_count = 3)]
fn million_triangles_4096(b: divan::Bencher) {
    let mesh = million();
    let options = RasterOptions::new(4096, 4096);
    b.bench(|| rasterize(divan::black_box(&mesh), &options).unwrap());
}

/// The gutter's growth alone: 8 passes of RGB around Spot's islands at 2048², as delight grows
/// its albedo.
#[divan::bench(sample_count = 20)]
fn dilate_spot_2048(b: divan::Bencher) {
    let Some(mesh) = spot() else { return };
    let options = RasterOptions { uv_range: UvRange::Wrap, gutter: 0, ..RasterOptions::new(2048, 2048) };
    let raster = rasterize(&mesh, &options).unwrap();
    let covered: Vec<bool> = (0..raster.texels()).map(|i| raster.is_covered(i)).collect();
    b.with_inputs(|| (vec![[0.5f32; 3]; raster.texels()], covered.clone())).bench_local_values(
        |(mut values, mut filled)| {
            relume_raster::dilate(&mut values, &mut filled, 2048, 2048, 8, relume_raster::dilate::mean_rgb)
        },
    );
}
