//! `relume demo`: the pipeline so far on generated inputs, so a newcomer needs no files.
//!
//! It builds an analytic sky with a sun, turns it into the paper's mirror-ball input and back,
//! prefilters both with `auto` and compares their irradiance, and rasterises a generated UV
//! sphere in texture space. Albedo solving and relighting join as their crates arrive.

use std::f32::consts::PI;
use std::time::Instant;

use anyhow::{Context, Result};
use glam::Vec3;
use relume_prefilter::error::{compare, fibonacci};
use relume_prefilter::{auto, bake};
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation};
use relume_raster::RasterOptions;
use serde_json::json;

use crate::args::DemoArgs;

/// A sky with a sun: blue above, a warm horizon, dim ground, and a small bright disc.
pub fn sky(width: usize) -> HdrImage {
    let height = width / 2;
    let sun = Direction::new(Vec3::new(0.5, 0.6, 0.62)).unwrap_or(Direction::Y);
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
    let out = &args.output;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the folder", out.display()))?;
    let bar = indicatif::ProgressBar::new(5);
    let ms = |t: Instant| t.elapsed().as_secs_f64() * 1e3;

    let t = Instant::now();
    let probe = Probe::new(sky(512), Mapping::LatLong, Rotation::IDENTITY)?;
    let ball = probe.resample(Mapping::MirrorBall, 256, 256, Rotation::IDENTITY)?;
    let back = ball.resample(Mapping::LatLong, 512, 256, Rotation::IDENTITY)?;
    let t_probe = ms(t);
    bar.inc(1);

    let t = Instant::now();
    let validation = fibonacci(256);
    let from_latlong = auto::choose(&probe, 0.01, &validation, 64 * 32)?;
    bar.inc(1);
    let from_ball = auto::choose(&ball, 0.01, &validation, 64 * 32)?;
    let agreement = compare(
        &from_ball.irradiance.eval_batch(&validation),
        &from_latlong.irradiance.eval_batch(&validation),
    );
    let irradiance = bake(from_latlong.irradiance.as_ref(), Mapping::LatLong, 128, 64)?;
    let t_prefilter = ms(t);
    bar.inc(1);

    let t = Instant::now();
    let sphere = relume_raster::uv_sphere(48, 96);
    let raster = relume_raster::rasterize(&sphere, &RasterOptions::new(256, 128))?;
    let t_raster = ms(t);
    bar.inc(1);

    let t = Instant::now();
    let preview = WriteOptions { exposure: -1.0, ..WriteOptions::default() };
    io::write_image(
        &out.join("sky_latlong.exr"),
        probe.image(),
        &WriteOptions { mapping: Some(Mapping::LatLong), ..preview },
    )?;
    io::write_image(&out.join("sky_latlong.png"), probe.image(), &preview)?;
    io::write_image(&out.join("sky_mirrorball.png"), ball.image(), &preview)?;
    io::write_image(&out.join("sky_roundtrip.png"), back.image(), &preview)?;
    io::write_image(
        &out.join("irradiance.exr"),
        &irradiance,
        &WriteOptions { mapping: Some(Mapping::LatLong), ..preview },
    )?;
    io::write_image(&out.join("irradiance.png"), &irradiance, &preview)?;
    let normals = HdrImage::from_fn(256, 128, |x, y| raster.normal[y * 256 + x].map(|c| 0.5 + 0.5 * c));
    io::write_image(
        &out.join("sphere_normals.png"),
        &normals,
        &WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..WriteOptions::default() },
    )?;
    let t_write = ms(t);
    bar.inc(1);
    bar.finish_and_clear();

    let p = |s: &relume_probe::ProbeStats| s.power[1];
    let report = json!({
        "probe": {
            "stages": ["sky", "mirror ball", "lat-long"],
            "power_green": [p(&probe.stats()), p(&ball.stats()), p(&back.stats())],
        },
        "prefilter": {
            "latlong": {"method": from_latlong.chosen.method.label(), "rel_max": from_latlong.chosen.error.rel_max},
            "mirrorball": {"method": from_ball.chosen.method.label(), "rel_max": from_ball.chosen.error.rel_max},
            "mirrorball_vs_latlong_rel_max": agreement.rel_max,
        },
        "raster": {"triangles": raster.stats.triangles, "texels_covered": raster.stats.texels_covered,
                   "degenerate_triangles": raster.stats.degenerate_triangles},
        "timings_ms": {"probe": t_probe, "prefilter": t_prefilter, "raster": t_raster, "write": t_write},
    });
    crate::report::write_json(&out.join("report.json"), &report)?;
    let text = serde_json::to_string_pretty(&report)?;
    println!(
        "relume demo: wrote {}/ (sky and mirror ball, irradiance, sphere normals, report.json)",
        out.display()
    );
    println!("{text}");
    Ok(())
}
