//! `relume demo`: the whole method on a generated world, so that a newcomer needs no files.
//!
//! 1. A "captured" radiance texture of a bumpy sphere under probe A (a Preetham sky with a sun),
//!    with 1% sensor noise and an exposure the solver is not told.
//! 2. Probe A as the paper's input: a mirror ball.
//! 3. The diffuse map from the capture and the ball, calibrated on a grey card in the texture.
//! 4. Relit under probe B (a studio), in texture space and from a camera, beside the raw
//!    capture and the ground truth: the paper's fig. 3, as `panel.png`.

mod scene;

use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use relume_albedo::{Calibration, Captured, Fill, SolveOptions, TexelStatus};
use relume_prefilter::{Irradiance, Method, auto, build};
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, HdrImage, Mapping, Probe, Rotation, color::Tonemap};
use relume_raster::RasterOptions;
use relume_render::{Background, Camera, MipMap, RenderOptions, Surface};
use serde_json::json;

use crate::args::DemoArgs;

/// Texture and view sizes: small enough to finish in seconds.
const TEXTURE: (usize, usize) = (512, 256);
const VIEW: usize = 384;
/// The capture's exposure, which the solver recovers from the grey card.
const EXPOSURE: f32 = 0.43;
/// Relative sensor noise per texel and channel (standard deviation).
const NOISE: f32 = 0.01;

/// A deterministic, roughly Gaussian number with mean 0 and deviation 1 for texel `i`, channel `c`.
fn noise(i: usize, c: usize) -> f32 {
    let mut z = (i as u64 * 3 + c as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut sum = 0.0;
    for _ in 0..3 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        sum += (z >> 40) as f32 / (1u64 << 24) as f32;
    }
    // The sum of three uniforms has mean 1.5 and variance 1/4.
    (sum - 1.5) * 2.0
}

/// Up to 1024 normals of covered texels, and how many there are.
fn mesh_normals(raster: &relume_raster::UvRaster) -> (Vec<Direction>, usize) {
    crate::delight_cmd::validation_normals(raster, 1024)
}

/// `relume demo`
pub fn run(args: &DemoArgs) -> Result<()> {
    let out = &args.output;
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the folder", out.display()))?;
    let t_start = Instant::now();
    let bar = crate::delight_cmd::stage_bar(7);
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mut timings = serde_json::Map::new();
    let mut stage = |name: &str, t: Instant| {
        timings.insert(name.into(), json!(ms(t.elapsed())));
        bar.inc(1);
    };

    bar.set_message("probes: a Preetham sky, a studio, and the sky as a mirror ball");
    let t = Instant::now();
    let probe_a = Probe::new(scene::sky(512), Mapping::LatLong, Rotation::IDENTITY)?;
    let probe_b = Probe::new(scene::studio(512), Mapping::LatLong, Rotation::IDENTITY)?;
    let ball = probe_a.resample(Mapping::MirrorBall, 384, 384, Rotation::IDENTITY)?;
    stage("probes", t);

    bar.set_message("mesh, UV raster and the true albedo");
    let t = Instant::now();
    let mesh = scene::mesh();
    let (tw, th) = TEXTURE;
    let raster = relume_raster::rasterize(&mesh, &RasterOptions { gutter: 0, ..RasterOptions::new(tw, th) })?;
    let uv = |x: usize, y: usize| ((x as f32 + 0.5) / tw as f32, (y as f32 + 0.5) / th as f32);
    let truth = HdrImage::from_fn(tw, th, |x, y| {
        let (u, v) = uv(x, y);
        scene::albedo(u, v)
    });
    stage("raster", t);

    bar.set_message("capturing the texture under the sky");
    let t = Instant::now();
    // The world the camera saw: the lat-long sky, integrated by a fine exact table, not by the
    // method the solver will choose.
    let world = Method::Table { level: 2, face: 48 };
    let lighting_a = build(&probe_a, &world)?;
    let mut captured = relume_render::relight_texture(&raster, &truth, None, lighting_a.as_ref(), 0)?;
    for (i, p) in captured.pixels_mut().iter_mut().enumerate() {
        for c in 0..3 {
            p[c] = (p[c] * EXPOSURE * (1.0 + NOISE * noise(i, c))).max(0.0);
        }
    }
    stage("capture", t);

    bar.set_message("delighting from the mirror ball");
    let t = Instant::now();
    let (validation, count) = mesh_normals(&raster);
    let choice_a = auto::choose(&ball, 0.01, &validation, count)?;
    let card: Vec<bool> = (0..tw * th)
        .map(|i| {
            let (u, v) = uv(i % tw, i / tw);
            scene::grey_card(u, v)
        })
        .collect();
    let options =
        SolveOptions { calibration: Some(Calibration { value: 0.18, mask: &card }), ..Default::default() };
    let capture = Captured { radiance: &captured, emission: None, clipped: None };
    let mut solution =
        relume_albedo::solve(&raster, &capture, choice_a.irradiance.as_ref(), &ball, &options)?;
    relume_albedo::fill(&mut solution, Fill::PushPull);
    relume_albedo::dilate_gutter(&mut solution, 8);
    let mut errors: Vec<f64> = Vec::new();
    for i in 0..tw * th {
        if solution.status[i] == TexelStatus::Valid && !card[i] {
            let (a, r) = (solution.albedo.pixels()[i], truth.pixels()[i]);
            for c in 0..3 {
                errors.push(((a[c] - r[c]).abs() / r[c]) as f64);
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let mean_error = errors.iter().sum::<f64>() / errors.len().max(1) as f64;
    let p95_error = errors.get(errors.len() * 95 / 100).copied().unwrap_or(0.0);
    stage("delight", t);

    bar.set_message("relighting under the studio");
    let t = Instant::now();
    let choice_b = auto::choose(&probe_b, 0.01, &validation, count)?;
    let relit =
        relume_render::relight_texture(&raster, &solution.albedo, None, choice_b.irradiance.as_ref(), 8)?;
    stage("relight", t);

    bar.set_message("camera views: raw capture, relit, ground truth");
    let t = Instant::now();
    let (min, max) = mesh
        .positions
        .iter()
        .fold((glam::Vec3::splat(f32::INFINITY), glam::Vec3::splat(f32::NEG_INFINITY)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let camera = Camera::framing(min, max, 35.0, 1.0)?;
    let view_options = RenderOptions { width: VIEW, height: VIEW, spp: 4, background: Background::Probe };
    let lighting_b = build(&probe_b, &world)?;
    let (raw_mip, albedo_mip, truth_mip) =
        (MipMap::new(&scaled(&captured, 1.0 / EXPOSURE)), MipMap::new(&solution.albedo), MipMap::new(&truth));
    let view = |surface: &Surface| relume_render::render(&mesh, &camera, surface, &probe_b, &view_options);
    let irradiance_b: &dyn Irradiance = choice_b.irradiance.as_ref();
    let mut raw = view(&Surface::Baked { texture: &raw_mip })?;
    let lit = view(&Surface::Relit { albedo: &albedo_mip, irradiance: irradiance_b })?;
    let real = view(&Surface::Relit { albedo: &truth_mip, irradiance: lighting_b.as_ref() })?;
    // The raw capture is in the sky's units, far brighter than the studio: match its mean to
    // the relit view's so that the panel compares the lighting baked into it, not its exposure.
    let mean_on_object = |film: &relume_render::Film| {
        let (sum, n) = film
            .image
            .pixels()
            .iter()
            .zip(&film.coverage)
            .filter(|(_, c)| **c == 1.0)
            .fold((0.0f64, 0usize), |(s, n), (p, _)| (s + relume_probe::luminance(*p) as f64, n + 1));
        sum / n.max(1) as f64
    };
    let matched = (mean_on_object(&lit) / mean_on_object(&raw).max(1e-12)) as f32;
    for (p, c) in raw.image.pixels_mut().iter_mut().zip(&raw.coverage) {
        *p = p.map(|v| v * (c * matched + (1.0 - c)));
    }
    let panel = HdrImage::from_fn(3 * VIEW, VIEW, |x, y| {
        let films = [&raw.image, &lit.image, &real.image];
        films[x / VIEW].get(x % VIEW, y)
    });
    let mut view_errors: Vec<f64> = Vec::new();
    for i in 0..VIEW * VIEW {
        if lit.coverage[i] == 1.0 {
            let (a, r) = (lit.image.pixels()[i], real.image.pixels()[i]);
            for c in 0..3 {
                view_errors.push(((a[c] - r[c]).abs() / r[c].max(1e-4)) as f64);
            }
        }
    }
    let view_mean = view_errors.iter().sum::<f64>() / view_errors.len().max(1) as f64;
    stage("render", t);

    bar.set_message("writing");
    let t = Instant::now();
    let exr = WriteOptions::default();
    let latlong = WriteOptions { mapping: Some(Mapping::LatLong), ..exr };
    let shown = WriteOptions { exposure: -1.0, ..exr };
    let plain = WriteOptions { tonemap: Tonemap::Clamp, ..exr };
    io::write_image(&out.join("probe_a_sky.exr"), probe_a.image(), &latlong)?;
    io::write_image(&out.join("probe_a_sky.png"), probe_a.image(), &shown)?;
    io::write_image(&out.join("probe_a_mirrorball.exr"), ball.image(), &exr)?;
    io::write_image(&out.join("probe_a_mirrorball.png"), ball.image(), &shown)?;
    io::write_image(&out.join("probe_b_studio.exr"), probe_b.image(), &latlong)?;
    io::write_image(&out.join("probe_b_studio.png"), probe_b.image(), &shown)?;
    io::write_image(&out.join("captured.exr"), &captured, &exr)?;
    io::write_image(&out.join("albedo_truth.exr"), &truth, &exr)?;
    io::write_image(&out.join("albedo.exr"), &solution.albedo, &exr)?;
    io::write_image(&out.join("albedo.png"), &solution.albedo, &plain)?;
    let confidence = HdrImage::new(tw, th, solution.confidence.iter().map(|c| [*c; 3]).collect())?;
    io::write_image(&out.join("confidence.png"), &confidence, &plain)?;
    io::write_image(&out.join("relit_studio.exr"), &relit, &exr)?;
    io::write_image(&out.join("panel.exr"), &panel, &exr)?;
    io::write_image(&out.join("panel.png"), &panel, &WriteOptions { exposure: 1.0, ..exr })?;
    stage("write", t);
    bar.finish_and_clear();
    timings.insert("total".into(), json!(ms(t_start.elapsed())));

    let c = solution.counts;
    let report = json!({
        "probes": {
            "a": {"model": "Preetham 1999, turbidity 3, sun 35° up", "mapping_seen_by_solver": "mirrorball",
                  "power": probe_a.stats().power, "mirrorball_power": ball.stats().power},
            "b": {"model": "studio: key, fill and rim lights", "power": probe_b.stats().power},
        },
        "capture": {"exposure_unknown_to_solver": EXPOSURE, "noise_rel_sd": NOISE, "texture": [tw, th]},
        "delight": {
            "method": choice_a.chosen.method.label(),
            "estimated_error": {"rel_rms": choice_a.chosen.error.rel_rms, "rel_max": choice_a.chosen.error.rel_max},
            "calibration_scale": solution.scale,
            "recovered_exposure": 1.0 / solution.scale,
            "texels": {"covered": c.covered, "valid": c.valid, "below_floor": c.below_floor, "filled": c.filled},
            "albedo_error_vs_truth": {"mean_rel": mean_error, "p95_rel": p95_error},
        },
        "relight": {
            "method": choice_b.chosen.method.label(),
            "estimated_error": {"rel_rms": choice_b.chosen.error.rel_rms, "rel_max": choice_b.chosen.error.rel_max},
            "view_error_vs_truth": {"mean_rel": view_mean},
        },
        "panel": ["raw capture (exposure-matched) in the studio", "relit diffuse map", "ground truth"],
        "raw_capture_display_gain": matched,
        "timings_ms": timings,
    });
    crate::report::write_json(&out.join("report.json"), &report)?;
    println!("relume demo: wrote {}/", out.display());
    println!(
        "  delit from a mirror ball with {}: albedo error {:.2}% mean, {:.2}% p95; exposure {:.3} recovered as {:.3}",
        choice_a.chosen.method.label(),
        100.0 * mean_error,
        100.0 * p95_error,
        EXPOSURE,
        1.0 / solution.scale
    );
    println!(
        "  relit under the studio with {}: view error {:.2}% mean against the ground truth",
        choice_b.chosen.method.label(),
        100.0 * view_mean
    );
    println!(
        "  panel.png: raw capture | relit | ground truth; report.json; {:.0} ms in all",
        ms(t_start.elapsed())
    );
    Ok(())
}

/// A scaled copy of an image.
fn scaled(image: &HdrImage, s: f32) -> HdrImage {
    let mut out = image.clone();
    out.scale([s; 3]);
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_noise_has_zero_mean_and_unit_deviation() {
        let n = 30_000;
        let values: Vec<f32> = (0..n).map(|i| super::noise(i, i % 3)).collect();
        let mean = values.iter().sum::<f32>() / n as f32;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / n as f32;
        assert!(mean.abs() < 0.02 && (var.sqrt() - 1.0).abs() < 0.03, "{mean} {var}");
    }

    #[test]
    fn the_sky_is_brightest_toward_the_sun_and_bluer_overhead_than_at_the_horizon() {
        let sky = super::scene::sky(256);
        let g = relume_probe::Geometry::new(relume_probe::Mapping::LatLong, 256, 128).unwrap();
        let sun = super::scene::sun_direction();
        let (sx, sy) = g.pixel_of(sun);
        let at_sun = sky.get(sx, sy);
        let zenith = sky.get(0, 0);
        let horizon = sky.get(((sx + 128) % 256).min(255), 63);
        assert!(at_sun[1] > 100.0 * zenith[1], "{at_sun:?} vs {zenith:?}");
        assert!(zenith[2] / zenith[0] > horizon[2] / horizon[0], "{zenith:?} vs {horizon:?}");
    }
}
