//! The photogrammetry use: a diffuse map from a captured texture and a probe. A sphere with a
//! striped albedo is "captured" under a sky, then solved; the example prints how close the
//! answer is. `cargo run -p relume-albedo --example delight`.

use relume_albedo::{Captured, Fill, SolveOptions, TexelStatus, fill, solve};
use relume_prefilter::{Method, build};
use relume_probe::{Direction, Geometry, HdrImage, Mapping, Probe, Rotation};
use relume_raster::{RasterOptions, rasterize, uv_sphere};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let g = Geometry::new(Mapping::LatLong, 64, 32)?;
    let sky = HdrImage::from_fn(64, 32, |x, y| match g.pixel_direction(x, y) {
        Some(d) if d.y() > 0.0 => [1.0, 1.1, 1.3],
        _ => [0.05; 3],
    });
    let probe = Probe::new(sky, Mapping::LatLong, Rotation::IDENTITY)?;
    let raster = rasterize(&uv_sphere(32, 64), &RasterOptions { gutter: 0, ..RasterOptions::new(128, 64) })?;
    let truth = |x: usize| if (x / 16).is_multiple_of(2) { [0.7, 0.3, 0.2] } else { [0.2, 0.4, 0.7] };
    // The capture: ρ·E/π by exact quadrature.
    let exact = build(&probe, &Method::Exact { level: 0 })?;
    let radiance = HdrImage::from_fn(128, 64, |x, y| {
        let n = Direction::new(glam::Vec3::from(raster.normal[y * 128 + x]));
        let e = n.map_or([0.0; 3], |n| exact.eval(n));
        let r = truth(x);
        [r[0] * e[0], r[1] * e[1], r[2] * e[2]]
    });
    let sh = build(&probe, &Method::Sh { order: 2, window: Default::default() })?;
    let captured = Captured { radiance: &radiance, emission: None, clipped: None };
    let mut solution = solve(raster.clone(), &captured, sh.as_ref(), &probe, &SolveOptions::default())?;
    let c = solution.counts;
    println!("{} covered texels: {} valid, {} below the irradiance floor", c.covered, c.valid, c.below_floor);
    let mut worst = 0.0f32;
    for (i, s) in solution.status.iter().enumerate() {
        if *s == TexelStatus::Valid {
            let (a, t) = (solution.albedo.pixels()[i], truth(i % 128));
            worst = (0..3).map(|k| (a[k] - t[k]).abs() / t[k]).fold(worst, f32::max);
        }
    }
    fill(&mut solution, Fill::PushPull);
    println!(
        "albedo mean {:.3} {:.3} {:.3}",
        solution.stats.mean[0], solution.stats.mean[1], solution.stats.mean[2]
    );
    println!("worst relative albedo error on valid texels: {worst:.4}");
    // Every digit, so that parallel and serial builds can be compared.
    println!("mean albedo, red: {}", solution.stats.mean[0]);
    Ok(())
}
