//! Reads a probe (or makes a sky with a sun), turns it into a mirror ball and back, and prints
//! what each step kept: `cargo run -p relume-probe --example mirror_ball [PROBE.hdr]`.

use relume_probe::io::{ReadOptions, read_image};
use relume_probe::{Direction, Geometry, HdrImage, Mapping, Probe, Rotation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let image = match std::env::args().nth(1) {
        Some(path) => read_image(std::path::Path::new(&path), &ReadOptions::default())?.image,
        None => {
            // A blue sky over a grey ground, with a small bright sun.
            let g = Geometry::new(Mapping::LatLong, 256, 128)?;
            let sun = Direction::new(glam::Vec3::new(0.3, 0.6, 0.7)).ok_or("zero vector")?;
            HdrImage::from_fn(256, 128, |x, y| match g.pixel_direction(x, y) {
                Some(d) if d.angle_to(sun) < 0.05 => [500.0, 450.0, 400.0],
                Some(d) if d.y() > 0.0 => [0.4, 0.6, 1.0],
                _ => [0.2; 3],
            })
        }
    };
    let probe = Probe::new(image, Mapping::LatLong, Rotation::IDENTITY)?;
    let ball = probe.resample(Mapping::MirrorBall, 256, 256, Rotation::IDENTITY)?;
    let back = ball.resample(Mapping::LatLong, 256, 128, Rotation::IDENTITY)?;
    for (name, p) in [("lat-long", &probe), ("mirror ball", &ball), ("back to lat-long", &back)] {
        let s = p.stats();
        let d = s.brightest_direction;
        println!(
            "{name:>16}: power {:.3} (green), brightest toward ({:.2}, {:.2}, {:.2})",
            s.power[1],
            d.x(),
            d.y(),
            d.z()
        );
    }
    let kept = ball.stats().power[1] / probe.stats().power[1];
    println!("the mirror ball keeps {:.1}% of the power", 100.0 * kept);
    // Every digit, so that parallel and serial builds can be compared.
    println!("ball power, green: {}", ball.stats().power[1]);
    Ok(())
}
