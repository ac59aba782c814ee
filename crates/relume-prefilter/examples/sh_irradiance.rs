//! The game-engine use: nine SH coefficients of a probe's radiance and the irradiance they give,
//! against exact quadrature. `cargo run -p relume-prefilter --example sh_irradiance`.

use relume_prefilter::metrics::{fibonacci, measure};
use relume_prefilter::{ExactIrradiance, Irradiance, Window, sh, sh_from_probe};
use relume_probe::{Geometry, HdrImage, Mapping, Probe, Rotation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A smooth sky: brighter overhead, warm toward +X.
    let g = Geometry::new(Mapping::LatLong, 128, 64)?;
    let image = HdrImage::from_fn(128, 64, |x, y| {
        let d = g.pixel_direction(x, y).map(|d| d.vec()).unwrap_or_default();
        [1.0 + 0.5 * d.y + 0.3 * d.x, 1.0 + 0.5 * d.y, 1.2 + 0.6 * d.y]
    });
    let probe = Probe::new(image, Mapping::LatLong, Rotation::IDENTITY)?;
    let coefficients = sh::project_probe(&probe, 2)?;
    println!("L00 = {:.4} {:.4} {:.4}", coefficients[0][0], coefficients[0][1], coefficients[0][2]);
    let irradiance = sh_from_probe(&probe, 2, Window::None)?;
    let normals = fibonacci(512);
    let reference = ExactIrradiance::new(&probe, 0)?.eval_batch(&normals);
    let error = measure(&irradiance, &normals, &reference);
    let up = irradiance.eval(relume_probe::Direction::Y);
    println!("E/pi facing up = {:.4} {:.4} {:.4}", up[0], up[1], up[2]);
    println!("order-2 SH against exact quadrature: max relative error {:.2e}", error.rel_max);
    // Every digit, so that parallel and serial builds can be compared.
    println!("rms relative error: {}", error.rel_rms);
    Ok(())
}
