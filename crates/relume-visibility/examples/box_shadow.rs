//! A box on a plane under a sky with a sun: the plane's texels the box shades, printed as
//! coarse ASCII, with the pass's counts. `cargo run -p relume-visibility --example box_shadow`.

use glam::{Vec2, Vec3};
use relume_probe::{Geometry, HdrImage, Mapping, Probe, Rotation};
use relume_raster::{Mesh, RasterOptions, rasterize};
use relume_visibility::{Lights, Mode, Occluders, texel_visibility};

/// A quad from `corner` along `a` and `b` (outward normal a × b), in UV rectangle `uv`.
fn quad(m: &mut Mesh, [corner, a, b]: [Vec3; 3], uv: [f32; 4]) {
    let k = m.positions.len() as u32;
    for (s, t) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        m.positions.push(corner + a * s + b * t);
        m.normals.push(a.cross(b).normalize());
        m.uvs.push(Vec2::new(uv[0] + (uv[2] - uv[0]) * s, uv[1] + (uv[3] - uv[1]) * t));
    }
    m.triangles.extend([[k, k + 1, k + 2], [k, k + 2, k + 3]]);
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut mesh = Mesh::default();
    quad(&mut mesh, [Vec3::new(-4.0, 0.0, -4.0), Vec3::Z * 8.0, Vec3::X * 8.0], [0.0, 0.0, 0.5, 1.0]);
    let (lo, d) = (Vec3::new(-1.0, 0.0, -1.0), Vec3::new(2.0, 1.5, 2.0));
    let (x, y, z) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
    let faces = [(lo, x, z), (lo + y, z, x), (lo, y, x), (lo + z, x, y), (lo, z, y), (lo + x, y, z)];
    for (k, (o, a, b)) in faces.into_iter().enumerate() {
        let u = 0.55 + 0.07 * k as f32;
        quad(&mut mesh, [o, a, b], [u, 0.1, u + 0.06, 0.16]);
    }
    let g = Geometry::new(Mapping::LatLong, 256, 128)?;
    let sun = Vec3::new(0.5, 0.6, 0.62).normalize();
    let sky = HdrImage::from_fn(256, 128, |px, py| {
        let dir = g.pixel_direction(px, py).map_or(Vec3::Y, |d| d.vec());
        if dir.dot(sun) > 0.999 { [2000.0; 3] } else { [0.3, 0.4, 0.6].map(|c| c * dir.y.max(0.0)) }
    });
    let probe = Probe::new(sky, Mapping::LatLong, Rotation::IDENTITY)?;
    let raster = rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(64, 32) })?;
    let occluders = Occluders::new(&mesh)?;
    let lights = Lights::from_probe(&probe)?;
    let v = texel_visibility(&occluders, &mesh, &raster, &lights, Mode::Auto { tolerance: 0.005 });
    let s = v.stats;
    println!("{} texels open, {} horizon, {} traced; {} rays", s.open, s.horizon, s.traced, s.rays);
    let shades = [' ', '.', ':', '-', '=', '+', '*', '#', '%', '@'];
    let mut shaded = 0;
    for row in 0..32 {
        let line: String = (0..32)
            .map(|col| {
                let i = row * 64 + col;
                if raster.triangle(i).is_none_or(|t| t >= 2) {
                    return ' ';
                }
                let lost = relume_probe::luminance(v.blocked[i]) / v.unblocked[i].max(1e-9);
                shaded += usize::from(lost > 0.5);
                shades[((1.0 - lost.clamp(0.0, 1.0)) * 9.0).round() as usize]
            })
            .collect();
        println!("{line}");
    }
    println!("{shaded} of the plane's texels lose more than half their light to the box");
    Ok(())
}
