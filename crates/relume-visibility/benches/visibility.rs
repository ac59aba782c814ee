//! Occlusion rays per second on Spot and on a generated 1M-triangle mesh, the whole
//! visibility pass of Spot at 1024² under a real probe, and the light Spot throws on itself:
//! the transport's closest-hit rays and one gather (what each bounce costs).
//!
//! `cargo bench -p relume-visibility`; the shared data is read from `../shared/data`.

use glam::Vec3;
use relume_probe::io::{ReadOptions, read_image};
use relume_probe::{Mapping, Probe, Rotation};
use relume_raster::{LoadOptions, Mesh, RasterOptions, UvRange, load, rasterize, uv_sphere};
use relume_visibility::{Lights, Mode, Occluders, Transport, texel_visibility};

fn main() {
    divan::main();
}

fn spot() -> Option<Mesh> {
    let path = relume_testkit::shared("meshes/spot/spot_triangulated.obj")?;
    Some(load(&path, &LoadOptions::default()).unwrap())
}

/// A sphere of about a million triangles, crumpled so that it shades itself.
fn million() -> Mesh {
    let mut m = uv_sphere(707, 708);
    for p in &mut m.positions {
        let (theta, phi) = (p.y.clamp(-1.0, 1.0).acos(), p.z.atan2(p.x));
        *p *= 1.0 + 0.2 * (9.0 * theta).sin() * (7.0 * phi).cos();
    }
    m
}

/// Rays from points on the mesh toward fixed directions above each face.
fn rays(mesh: &Mesh, occluders: &Occluders, count: usize) -> u64 {
    let mut escaped = 0u64;
    for k in 0..count {
        let f = (k * 7919) % mesh.triangles.len();
        let [a, b, c] = mesh.triangles[f].map(|i| mesh.positions[i as usize]);
        let g = occluders.normal(f as u32);
        if g == Vec3::ZERO {
            continue;
        }
        let phi = k as f32 * 2.399_963;
        let z = ((k % 97) as f32 + 0.5) / 97.0;
        let (u, v) = g.any_orthonormal_pair();
        let d =
            (u * phi.cos() * (1.0 - z * z).sqrt() + v * phi.sin() * (1.0 - z * z).sqrt() + g * z).normalize();
        escaped += u64::from(occluders.escapes((a + b + c) / 3.0, g, d));
    }
    escaped
}

#[divan::bench(args = [100_000])]
fn spot_rays(bencher: divan::Bencher, count: usize) {
    let Some(mesh) = spot() else { return };
    let occluders = Occluders::new(&mesh).unwrap();
    bencher.counter(divan::counter::ItemsCount::new(count)).bench(|| rays(&mesh, &occluders, count));
}

#[divan::bench(args = [100_000], sample_count = 5)]
fn million_triangle_rays(bencher: divan::Bencher, count: usize) {
    let mesh = million();
    let occluders = Occluders::new(&mesh).unwrap();
    bencher.counter(divan::counter::ItemsCount::new(count)).bench(|| rays(&mesh, &occluders, count));
}

#[divan::bench(sample_count = 3)]
fn spot_1024_under_kiara(bencher: divan::Bencher) {
    let (Some(mesh), Some(path)) =
        (spot(), relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr"))
    else {
        return;
    };
    let raster =
        rasterize(&mesh, &RasterOptions { uv_range: UvRange::Wrap, ..RasterOptions::new(1024, 1024) })
            .unwrap();
    let image = read_image(&path, &ReadOptions::default()).unwrap().image;
    let probe = Probe::new(image, Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let lights = Lights::from_probe(&probe).unwrap();
    bencher.bench(|| {
        let occluders = Occluders::new(&mesh).unwrap();
        let stats = texel_visibility(&occluders, &mesh, &raster, &lights, Mode::On).stats;
        eprintln!("{stats:?}");
        stats
    });
}

/// Spot at 1024², its occluders, and its visibility under a white sky: what the transport needs.
fn spot_1024() -> Option<(Mesh, relume_raster::UvRaster, Occluders, relume_visibility::Visibility)> {
    let mesh = spot()?;
    let raster =
        rasterize(&mesh, &RasterOptions { uv_range: UvRange::Wrap, ..RasterOptions::new(1024, 1024) })
            .unwrap();
    let occluders = Occluders::new(&mesh).unwrap();
    let visibility = texel_visibility(&occluders, &mesh, &raster, &Lights::uniform().unwrap(), Mode::On);
    Some((mesh, raster, occluders, visibility))
}

/// The light Spot throws on itself at 1024²: building the transport (the closest-hit rays),
/// then one gather of a radiance texture, which each bounce of relighting repeats.
#[divan::bench(sample_count = 3)]
fn spot_1024_transport(bencher: divan::Bencher) {
    let Some((mesh, raster, occluders, visibility)) = spot_1024() else { return };
    bencher.bench(|| {
        let transport = Transport::new(&occluders, &mesh, &raster, &visibility);
        eprintln!("{:?}", transport.stats);
        transport.stats.rays
    });
}

#[divan::bench(sample_count = 5)]
fn spot_1024_gather(bencher: divan::Bencher) {
    let Some((mesh, raster, occluders, visibility)) = spot_1024() else { return };
    let transport = Transport::new(&occluders, &mesh, &raster, &visibility);
    let radiance = vec![[0.5f32; 3]; raster.texels()];
    bencher.bench(|| transport.gather(&radiance));
}

/// Every face's elevation bound (what decides which texels need rays at all), on Spot and on
/// the crumpled sphere at a tenth of a million triangles.
#[divan::bench(sample_count = 5)]
fn elevation_bounds(bencher: divan::Bencher) {
    let mut mesh = uv_sphere(223, 224);
    for p in &mut mesh.positions {
        let (theta, phi) = (p.y.clamp(-1.0, 1.0).acos(), p.z.atan2(p.x));
        *p *= 1.0 + 0.2 * (9.0 * theta).sin() * (7.0 * phi).cos();
    }
    let meshes: Vec<Mesh> = spot().into_iter().chain([mesh]).collect();
    let occluders: Vec<Occluders> = meshes.iter().map(|m| Occluders::new(m).unwrap()).collect();
    bencher.bench(|| {
        let mut sum = 0.0f32;
        for (mesh, occluders) in meshes.iter().zip(&occluders) {
            for (f, t) in mesh.triangles.iter().enumerate() {
                sum += occluders.elevation_bound(f as u32, t.map(|i| mesh.positions[i as usize]));
            }
        }
        sum
    });
}
