//! `relume demo`: the pipeline on generated inputs, so a newcomer needs no files.
//!
//! Today it covers probe I/O: it builds an analytic sky, turns it into the paper's mirror-ball
//! input and back, and reports how much power each step kept.

use std::f32::consts::PI;

use anyhow::{Context, Result};
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use serde_json::json;

use crate::args::DemoArgs;

/// A sky with a sun: blue above, a warm horizon, dim ground, and a small bright disc.
pub fn sky(width: usize) -> HdrImage {
    let height = width / 2;
    let sun = Direction::new(glam::Vec3::new(0.5, 0.6, 0.62)).unwrap_or(Direction::Y);
    let geometry = relume_probe::Geometry::new(Mapping::LatLong, width, height).ok();
    HdrImage::from_fn(width, height, |x, y| {
        let d = geometry.and_then(|g| g.pixel_direction(x, y)).unwrap_or(Direction::Y);
        let up = d.y();
        let base = if up > 0.0 {
            let t = up.powf(0.4);
            [0.9 - 0.6 * t, 0.9 - 0.35 * t, 1.0]
        } else {
            [0.25, 0.22, 0.2]
        };
        let sun_gain = if d.angle_to(sun) < 2.0 * PI / 180.0 { 2000.0 } else { 0.0 };
        base.map(|c| c + sun_gain)
    })
}

/// `relume demo`
pub fn run(args: &DemoArgs) -> Result<()> {
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create the folder", args.output.display()))?;
    let bar = indicatif::ProgressBar::new(3);
    let t0 = std::time::Instant::now();
    let probe = Probe::new(sky(512), Mapping::LatLong, Rotation::IDENTITY)?;
    bar.inc(1);
    let ball = probe.resample(Mapping::MirrorBall, 256, 256, Rotation::IDENTITY)?;
    bar.inc(1);
    let back = ball.resample(Mapping::LatLong, 512, 256, Rotation::IDENTITY)?;
    bar.inc(1);
    bar.finish_and_clear();
    let options = WriteOptions { exposure: -1.0, ..WriteOptions::default() };
    let out = &args.output;
    io::write_image(
        &out.join("sky_latlong.exr"),
        probe.image(),
        &WriteOptions { mapping: Some(Mapping::LatLong), ..options },
    )?;
    io::write_image(&out.join("sky_latlong.png"), probe.image(), &options)?;
    io::write_image(&out.join("sky_mirrorball.png"), ball.image(), &options)?;
    io::write_image(&out.join("sky_roundtrip.png"), back.image(), &options)?;
    let p = |s: &relume_probe::ProbeStats| s.power[1];
    let report = json!({
        "stages": ["sky", "mirror ball", "lat-long"],
        "power_green": [p(&probe.stats()), p(&ball.stats()), p(&back.stats())],
        "seconds": t0.elapsed().as_secs_f64(),
    });
    let text = serde_json::to_string_pretty(&report)?;
    io::write_atomically(&out.join("report.json"), |f| {
        std::io::Write::write_all(f, text.as_bytes()).map_err(|e| e.to_string())
    })?;
    println!("relume demo: wrote {}/ (sky_latlong.exr, previews, report.json)", out.display());
    println!("{text}");
    Ok(())
}
