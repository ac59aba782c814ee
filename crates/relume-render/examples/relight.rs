//! Relights a diffuse map from a camera: a sphere of albedo ½ under a studio with one softbox,
//! printed as coarse ASCII. `cargo run -p relume-render --example relight`.

use relume_prefilter::auto;
use relume_prefilter::metrics::fibonacci;
use relume_probe::{Direction, Geometry, HdrImage, Mapping, Probe, Rotation};
use relume_render::{Background, Camera, MipMap, RenderOptions, Surface, render};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let g = Geometry::new(Mapping::LatLong, 128, 64)?;
    let light = Direction::new(glam::Vec3::new(-0.5, 0.6, 0.6)).ok_or("zero vector")?;
    let studio = HdrImage::from_fn(128, 64, |x, y| match g.pixel_direction(x, y) {
        Some(d) if d.angle_to(light) < 0.3 => [8.0; 3],
        _ => [0.05; 3],
    });
    let probe = Probe::new(studio, Mapping::LatLong, Rotation::IDENTITY)?;
    let choice = auto::choose(&probe, 0.01, &fibonacci(256), 40 * 20)?;
    println!("auto chose {}", choice.chosen.method.label());
    let albedo = MipMap::new(&HdrImage::filled(8, 8, [0.5; 3]));
    let mesh = relume_raster::uv_sphere(24, 48);
    let camera = Camera::look_at(glam::Vec3::new(0.0, 0.0, 4.0), glam::Vec3::ZERO, glam::Vec3::Y, 35.0)?;
    let options = RenderOptions { width: 40, height: 20, spp: 4, background: Background::Color([0.0; 3]) };
    let surface = Surface::Relit { albedo: &albedo, irradiance: choice.irradiance.as_ref() };
    let film = render(&mesh, &camera, &surface, &probe, &options)?;
    let shades = [' ', '.', ':', '-', '=', '+', '*', '#', '%', '@'];
    let brightest = film.image.pixels().iter().map(|p| p[1]).fold(0.0f32, f32::max).max(1e-6);
    for y in 0..20 {
        let row: String = (0..40)
            .map(|x| {
                let v = (film.image.get(x, y)[1] / brightest).sqrt();
                shades[((v.clamp(0.0, 0.999)) * shades.len() as f32) as usize]
            })
            .collect();
        println!("{row}");
    }
    let lit = film.image.get(14, 7)[1];
    let dark = film.image.get(27, 13)[1];
    println!("the side facing the softbox is {:.1}x brighter than the far side", lit / dark.max(1e-6));
    // Every digit, so that parallel and serial builds can be compared.
    println!("brightest pixel, green: {brightest}");
    Ok(())
}
