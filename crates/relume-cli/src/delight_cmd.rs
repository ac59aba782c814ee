//! `relume delight`: the diffuse map from a mesh, its captured radiance texture and a probe.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use relume_albedo::{AboveOne, Calibration, Captured, Fill, SolveOptions, TexelStatus};
use relume_probe::io::{self, ReadOptions, WriteOptions};
use relume_probe::{Direction, HdrImage, color::Tonemap, luminance};
use relume_raster::{NO_TRIANGLE, UvRaster};
use serde_json::{Value, json};

use crate::args::{DelightArgs, MethodArgs, PixelTypeArg, ProbeInput};
use crate::prefilter_cmd::{self, Selection};
use crate::probe_cmd::{self, BadPixelPolicy};
use crate::report::write_json;

/// Validation normals taken from the mesh for `auto`: enough for a stable maximum.
const VALIDATION: usize = 1024;

/// A texture read for the solve, in probe units.
pub struct Texture {
    pub image: HdrImage,
    /// Per pixel, whether an LDR channel sat at its maximum.
    pub clipped: Option<Vec<bool>>,
}

/// Reads a texture: HDR formats as linear, LDR ones sRGB-decoded with their clipped pixels.
/// NaN and Inf are an error naming the file unless `--sanitize` zeroes them.
pub fn read_texture(path: &Path, input: &ProbeInput, gain: f32) -> Result<Texture> {
    let options = ReadOptions { max_pixels: input.max_pixels, ..ReadOptions::default() };
    let mut loaded = io::read_image(path, &options)?;
    let bad = loaded.image.pixels().iter().position(|p| p.iter().any(|c| !c.is_finite()));
    if let Some(i) = bad {
        if input.sanitize {
            for p in loaded.image.pixels_mut() {
                *p = p.map(|c| if c.is_finite() { c } else { 0.0 });
            }
        } else {
            let w = loaded.image.width();
            bail!(
                "{}: NaN or Inf pixels, the first at ({}, {}); fix the file or pass --sanitize",
                path.display(),
                i % w,
                i / w
            );
        }
    }
    let clipped = (!loaded.format.is_hdr())
        .then(|| loaded.image.pixels().iter().map(|p| p.iter().any(|c| *c >= 1.0)).collect());
    if gain != 1.0 {
        loaded.image.scale([gain; 3]);
    }
    Ok(Texture { image: loaded.image, clipped })
}

/// A mask image: white (luminance above ½) where it holds.
fn read_mask(path: &Path, input: &ProbeInput, size: (usize, usize)) -> Result<Vec<bool>> {
    let options = ReadOptions { max_pixels: input.max_pixels, ..ReadOptions::default() };
    let image = io::read_image(path, &options)?.image;
    if (image.width(), image.height()) != size {
        bail!(
            "{}: the mask is {}x{} but the texture is {}x{}",
            path.display(),
            image.width(),
            image.height(),
            size.0,
            size.1
        );
    }
    Ok(image.pixels().iter().map(|p| luminance(*p) > 0.5).collect())
}

/// Up to `n` normals of covered texels, spread over the texture, for `auto`'s validation.
pub fn validation_normals(raster: &UvRaster, n: usize) -> (Vec<Direction>, usize) {
    let normals: Vec<Direction> = (0..raster.triangle.len())
        .filter(|&i| raster.triangle[i] != NO_TRIANGLE)
        .filter_map(|i| Direction::new(glam::Vec3::from(raster.normal[i])))
        .collect();
    let count = normals.len();
    let step = count.div_ceil(n.max(1)).max(1);
    (normals.into_iter().step_by(step).collect(), count)
}

/// Chooses the irradiance method for this probe and these normals, as `relume prefilter` does.
pub fn select_for_mesh(
    probe: &relume_probe::Probe,
    method: &MethodArgs,
    raster: &UvRaster,
    what: &Path,
) -> Result<Selection> {
    let (validation, count) = validation_normals(raster, VALIDATION);
    if validation.is_empty() {
        bail!("{}: no texel of the texture is covered by the mesh's UVs", what.display());
    }
    prefilter_cmd::select(probe, method, &validation, count)
}

/// A scoped thread's result; a panic in it goes on in the caller.
fn joined<T>(handle: std::thread::ScopedJoinHandle<'_, T>) -> T {
    handle.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

/// A spinner that draws only on a terminal.
pub fn stage_bar(stages: u64) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(stages);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} [{pos}/{len}] {msg} {elapsed}") {
        bar.set_style(style);
    }
    bar.enable_steady_tick(Duration::from_millis(100));
    bar
}

fn stats_json(s: &relume_albedo::AlbedoStats) -> Value {
    json!({"mean": s.mean, "p01": s.p01, "p99": s.p99})
}

/// `relume delight`
pub fn run(args: &DelightArgs) -> Result<()> {
    let t_start = Instant::now();
    let bar = stage_bar(6);
    bar.set_message("loading");
    let mut inputs: Vec<PathBuf> = vec![args.mesh.clone(), args.radiance.clone()];
    inputs.extend(args.emission.iter().cloned());
    inputs.extend(args.reference_mask.iter().cloned());
    if !(args.scale.is_finite() && args.scale > 0.0 && args.exposure.is_finite()) {
        bail!("--scale must be positive and --exposure finite");
    }
    let gain = args.scale * args.exposure.exp2();
    // The three big inputs are read side by side; their errors are reported in the order the
    // reads would have run one after another, so a message does not depend on timing.
    let (mesh, texture, input) = std::thread::scope(|scope| {
        let mesh = scope.spawn(|| crate::raster_cmd::load_mesh(&args.mesh, &args.mesh_input));
        let probe = scope.spawn(|| probe_cmd::load(&args.probe, &args.probe_input, BadPixelPolicy::Reject));
        let texture = read_texture(&args.radiance, &args.probe_input, gain);
        (joined(mesh), texture, joined(probe))
    });
    let mesh = mesh?;
    let texture = texture?;
    let size = (texture.image.width(), texture.image.height());
    if size.0 < 2 || size.1 < 2 {
        bail!("{}: a {}x{} texture is too small to solve", args.radiance.display(), size.0, size.1);
    }
    let emission = match &args.emission {
        Some(path) => {
            let e = read_texture(path, &args.probe_input, gain)?;
            if (e.image.width(), e.image.height()) != size {
                bail!(
                    "{}: the emission is {}x{} but the radiance texture is {}x{}",
                    path.display(),
                    e.image.width(),
                    e.image.height(),
                    size.0,
                    size.1
                );
            }
            Some(e.image)
        }
        None => None,
    };
    let mask = args.reference_mask.as_ref().map(|p| read_mask(p, &args.probe_input, size)).transpose()?;
    let input = input?;
    probe_cmd::report_warnings(&input);
    inputs.extend(input.files.iter().cloned());
    for out in [Some(&args.output), args.png.as_ref(), args.confidence.as_ref(), args.report.as_ref()]
        .into_iter()
        .flatten()
    {
        probe_cmd::refuse_overwrite(out, &inputs)?;
    }
    let probe = &input.probe;
    let t_load = t_start.elapsed();
    bar.inc(1);

    bar.set_message("rasterising");
    let t = Instant::now();
    let raster = crate::raster_cmd::rasterize(&mesh, &args.mesh, &args.mesh_input, size, 0)?;
    let t_raster = t.elapsed();
    bar.inc(1);

    bar.set_message("prefiltering");
    let t = Instant::now();
    let Selection { method, irradiance, error, extra, mut warnings } =
        select_for_mesh(probe, &args.method, &raster, &args.mesh)?;
    let t_prefilter = t.elapsed();
    bar.inc(1);

    bar.set_message("solving");
    let t = Instant::now();
    let captured = Captured {
        radiance: &texture.image,
        emission: emission.as_ref(),
        clipped: texture.clipped.as_deref(),
    };
    let options = SolveOptions {
        floor: args.irradiance_floor,
        above_one: if args.clamp { AboveOne::Clamp } else { AboveOne::Flag },
        calibration: match (args.reference_albedo, &mask) {
            (Some(value), Some(mask)) => Some(Calibration { value, mask }),
            _ => None,
        },
    };
    let mut solution = relume_albedo::solve(&raster, &captured, irradiance.as_ref(), probe, &options)
        .with_context(|| format!("{}: solving for albedo", args.radiance.display()))?;
    let t_solve = t.elapsed();
    bar.inc(1);

    bar.set_message("filling");
    let t = Instant::now();
    relume_albedo::fill(&mut solution, if args.no_fill { Fill::Black } else { Fill::PushPull });
    relume_albedo::dilate_gutter(&mut solution, args.gutter);
    let t_fill = t.elapsed();
    bar.inc(1);

    bar.set_message("writing");
    let t = Instant::now();
    let write_options = WriteOptions {
        tonemap: Tonemap::Clamp,
        pixel_type: match args.pixel_type {
            PixelTypeArg::Half => io::PixelType::F16,
            PixelTypeArg::Float => io::PixelType::F32,
        },
        ..Default::default()
    };
    io::write_image(&args.output, &solution.albedo, &write_options)
        .with_context(|| format!("{}: writing the albedo", args.output.display()))?;
    if let Some(path) = &args.png {
        io::write_image(path, &solution.albedo, &write_options)?;
    }
    if let Some(path) = &args.confidence {
        let image = HdrImage::new(size.0, size.1, solution.confidence.iter().map(|c| [*c; 3]).collect())?;
        io::write_image(path, &image, &write_options)?;
    }
    let t_write = t.elapsed();
    bar.inc(1);
    bar.finish_and_clear();

    let c = solution.counts;
    let percent = |n: usize| 100.0 * n as f64 / c.covered.max(1) as f64;
    if c.albedo_above_one > 0 {
        warnings.push(format!(
            "{} texels ({:.2}% of covered) have albedo above 1, which no passive surface has: the exposure, --scale or --probe-scale is probably wrong{}",
            c.albedo_above_one,
            percent(c.albedo_above_one),
            if args.clamp { "; clamped to 1" } else { " (--clamp clips them)" }
        ));
    }
    if c.covered > 0 && c.valid * 2 < c.covered {
        warnings.push(format!(
            "only {:.1}% of covered texels could be solved; the rest are {}",
            percent(c.valid),
            if args.no_fill { "black" } else { "filled from their neighbours" }
        ));
    }
    if c.clipped > 0 {
        warnings.push(format!("{} texels clipped in the capture and were not solved", c.clipped));
    }
    if c.negative_radiance > 0 {
        warnings.push(format!(
            "{} channel values were negative after subtracting the emission and were clamped to 0",
            c.negative_radiance
        ));
    }
    if c.overlapping > 0 {
        warnings.push(format!(
            "{} texels are covered by overlapping UV islands; their albedo belongs to one of the surfaces",
            c.overlapping
        ));
    }
    if c.no_normal > 0 {
        warnings.push(format!("{} covered texels have no usable normal", c.no_normal));
    }
    warnings.extend(mesh.warnings.iter().map(|w| format!("{}: {w}", args.mesh.display())));
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mut report = json!({
        "mesh": args.mesh.display().to_string(),
        "radiance": args.radiance.display().to_string(),
        "probe": args.probe.display().to_string(),
        "width": size.0, "height": size.1,
        "method": method.name(),
        "params": prefilter_cmd::params_json(&method),
        "label": method.label(),
        "tolerance": args.method.tolerance,
        "estimated_error": {"rel_rms": error.rel_rms, "rel_max": error.rel_max, "normals": "the mesh's"},
        "texels": {
            "covered": c.covered, "valid": c.valid, "below_floor": c.below_floor, "clipped": c.clipped,
            "overlapping": c.overlapping, "albedo_above_one": c.albedo_above_one,
            "no_normal": c.no_normal, "negative_radiance": c.negative_radiance,
            "filled": c.filled, "gutter": c.gutter,
        },
        "irradiance_floor": {"fraction": args.irradiance_floor, "e_over_pi": solution.floor},
        "albedo": stats_json(&solution.stats),
        "scale": solution.scale,
        "texture_gain": gain,
        "mirror_ball_rim": solution.rim_share.as_ref().map(|r| {
            let valid: Vec<f32> = r.iter().zip(&solution.status).filter(|(_, s)| **s == TexelStatus::Valid).map(|(v, _)| *v).collect();
            json!({"mean_share": valid.iter().sum::<f32>() / valid.len().max(1) as f32})
        }),
        "timings_ms": {
            "load": ms(t_load), "raster": ms(t_raster), "prefilter": ms(t_prefilter), "solve": ms(t_solve),
            "fill": ms(t_fill), "write": ms(t_write), "total": ms(t_start.elapsed()),
        },
        "warnings": warnings,
    });
    crate::report::finish(&mut report, extra, &warnings);
    eprintln!(
        "relume: {} (estimated max relative error {:.4}); {} of {} texels valid, {} filled; albedo mean {:.3} {:.3} {:.3}{} -> {}",
        method.label(),
        error.rel_max,
        c.valid,
        c.covered,
        c.filled,
        solution.stats.mean[0],
        solution.stats.mean[1],
        solution.stats.mean[2],
        if solution.scale != 1.0 {
            format!(", calibration scale {:.4}", solution.scale)
        } else {
            String::new()
        },
        args.output.display()
    );
    if let Some(path) = &args.report {
        write_json(path, &report)?;
    }
    Ok(())
}
