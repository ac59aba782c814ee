//! `relume prefilter`: diffuse irradiance by any method, with its measured error.

use anyhow::Result;
use relume_prefilter::metrics::fibonacci;
use relume_prefilter::{ExactIrradiance, Irradiance, Method, auto, bake, sh};
use relume_probe::io::WriteOptions;
use relume_probe::{Mapping, Probe};
use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::args::PrefilterArgs;
use crate::inputs::{self, BadPixelPolicy, ProbePixels};
use crate::lighting::{self, Selection};
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::preview;
use crate::report::{MethodReport, Normals, is_png, show_warnings};
use crate::stages::{Stages, Timings};

/// Directions on which errors are estimated: enough for a stable maximum, few enough to be fast.
const VALIDATION: usize = 256;
/// Directions on which SH negativity is measured.
const NEGATIVITY: usize = 4096;

/// How far below zero a series method rings, against the exact minimum.
#[derive(Serialize, Default)]
struct Ringing {
    /// The share of directions where some channel of E is negative before clamping.
    negative_fraction: f64,
    /// The method's minimum luminance of E/π, unclamped.
    #[serde(skip_serializing_if = "Option::is_none")]
    min_irradiance: Option<f64>,
    /// Exact quadrature's minimum over the same directions.
    #[serde(skip_serializing_if = "Option::is_none")]
    exact_min_irradiance: Option<f64>,
}

/// The `--report` of `relume prefilter`.
#[derive(Serialize)]
struct PrefilterReport {
    probe: String,
    probe_pixels: ProbePixels,
    #[serde(flatten)]
    method: MethodReport,
    #[serde(flatten)]
    ringing: Ringing,
    /// The exposure of the PNG preview, in stops, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    preview_exposure: Option<f32>,
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// Negativity and ringing, for methods whose series can go negative; warnings say what it means.
fn ringing(
    probe: &Probe,
    selection: &Selection,
    tolerance: f64,
    warnings: &mut Vec<String>,
) -> Result<Ringing> {
    let dirs = fibonacci(NEGATIVITY);
    let Some(neg) = selection.irradiance.negativity(&dirs) else { return Ok(Ringing::default()) };
    // The reference's cells, where it read them, coarsened: the probe is not read again.
    let level = auto::readable_level(probe, auto::reference_level(probe).max(4));
    let exact = match &selection.cells {
        Some(cells) if cells.level() == level => ExactIrradiance::from_cells(cells),
        Some(cells) => ExactIrradiance::from_cells(&cells.coarsen(level, probe.geometry())?),
        None => ExactIrradiance::new(probe, level)?,
    };
    let exact_min = exact
        .eval_batch(&dirs)
        .iter()
        .map(|e| relume_probe::luminance(*e) as f64)
        .fold(f64::INFINITY, f64::min);
    let undershoot = if exact_min > 0.0 { (exact_min - neg.min) / exact_min } else { 0.0 };
    let name = selection.method.label();
    if neg.negative_fraction > 0.0 {
        warnings.push(format!(
            "{name} rings: E is negative over {:.2}% of the sphere (minimum luminance {:.4}); evaluation clamps it to 0",
            100.0 * neg.negative_fraction,
            neg.min
        ));
    } else if undershoot > tolerance && selection.error.as_ref().is_none_or(|e| e.stats.rel_max > tolerance) {
        warnings.push(format!(
            "{name} rings: its minimum E/π undershoots the exact minimum by {:.1}%, a sign of compact bright sources ({})",
            100.0 * undershoot,
            ringing_advice(&selection.method)
        ));
    }
    Ok(Ringing {
        negative_fraction: neg.negative_fraction,
        min_irradiance: Some(neg.min),
        exact_min_irradiance: Some(exact_min),
    })
}

/// What to change when `method` rings: a hybrid already takes sources out, so it needs more of
/// them taken, or a remainder that cannot ring.
fn ringing_advice(method: &Method) -> &'static str {
    match method {
        Method::Hybrid(_) => "raise --sources or lower --threshold, or use --remainder exact",
        _ => "try --method hybrid",
    }
}

/// Plans the irradiance map, the coefficients and the report.
fn plan(args: &PrefilterArgs, inputs: &[std::path::PathBuf]) -> Result<Outputs> {
    let mut planned = Vec::new();
    planned.extend(args.output.as_deref().map(|p| (p, Kind::Image)));
    planned.extend(args.sh_json.as_deref().map(|p| (p, Kind::Other)));
    planned.extend(args.report.report.as_deref().map(|p| (p, Kind::Other)));
    Outputs::plan(&planned, inputs)
}

/// What prefiltering needs at its peak: the decoded probe, its sources, and the map baked.
fn estimate(args: &PrefilterArgs, files: &[std::path::PathBuf], out_pixels: usize) -> memory::Estimate {
    memory::Estimate::new(
        memory::probe(files),
        2 * memory::IMAGE_PER_PIXEL * out_pixels as u64,
        format!("prefiltering {}", memory::named_size(&args.probe)),
        "probe convert --size makes a smaller probe".into(),
    )
}

/// The typed flags that changed nothing: a method's settings it does not read (`--order` counts
/// for `--sh-json`, which writes the probe's SH of that order whatever the method), the output
/// flags no output takes, and a map's size without a map.
fn unused_flags(args: &PrefilterArgs) -> Vec<String> {
    let sh_json: &[crate::args::Setting] =
        if args.sh_json.is_some() { &[crate::args::Setting::Order] } else { &[] };
    let mut warnings: Vec<String> = lighting::unused_settings(&args.method, sh_json).into_iter().collect();
    let images: Vec<&Path> = args.output.iter().map(PathBuf::as_path).collect();
    warnings.extend(crate::outputs::unused_output_flags(&images, Some(&args.preview), args.pixel_type));
    if args.size.is_some() && args.output.is_none() {
        warnings.push("--size is not used: it sizes the irradiance map, and no -o names one".into());
    }
    warnings
}

/// `relume prefilter`
pub fn run(args: &PrefilterArgs) -> Result<()> {
    let files = inputs::probe_files(&args.probe, &args.input)?;
    let outputs = plan(args, &files)?;
    let to = Mapping::from(args.to);
    let (w, h) = match args.size {
        Some(s) => s.for_mapping(to).map_err(|e| anyhow::anyhow!("--size {s}: {e}"))?,
        None => to.size_for(if to == Mapping::LatLong { 128 } else { 64 }),
    };
    let estimate = estimate(args, &files, w * h);
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(3);
    let input = stages.run("load", "loading", || {
        inputs::probe(&args.probe, &args.input, &args.images, BadPixelPolicy::Refuse)
    })?;
    let mut warnings = inputs::probe_warnings(&input);
    warnings.extend(unused_flags(args));
    let probe = &input.probe;
    let (selection, ringing, image) = stages.run("prefilter", "prefiltering", || -> Result<_> {
        let validation = fibonacci(VALIDATION);
        let selection = lighting::select(probe, &args.method, &validation, Normals::Fibonacci, w * h)?;
        let ringing = ringing(probe, &selection, args.method.tolerance, &mut warnings)?;
        let image =
            args.output.as_ref().map(|_| bake(selection.irradiance.as_ref(), to, w, h)).transpose()?;
        Ok((selection, ringing, image))
    })?;
    warnings.extend(selection.warnings.iter().cloned());
    let exposure = image.as_ref().map(|i| preview::stops(args.preview.exposure(), i));
    stages.run("write", "writing", || -> Result<()> {
        if let (Some(path), Some(image)) = (&args.output, &image) {
            let options = WriteOptions {
                mapping: Some(to),
                pixel_type: args.pixel_type.unwrap_or_default().into(),
                exposure: exposure.unwrap_or(0.0),
                tonemap: args.preview.tonemap().into(),
                ..WriteOptions::default()
            };
            outputs.write_image(path, image, &options)?;
        }
        if let Some(path) = &args.sh_json {
            let order = args.method.order;
            let coefficients = sh::project_probe(probe, order)?;
            let json = serde_json::json!({"order": order, "convention": "ramamoorthi-hanrahan", "coefficients": coefficients});
            outputs.write_json(path, &json)?;
        }
        Ok(())
    })?;
    let clamps = selection.irradiance.clamp_count();
    if clamps > 0 {
        warnings.push(format!("{clamps} evaluations clamped a negative E to 0"));
    }
    let timings = stages.finish();
    show_warnings(&warnings);
    let rms = selection.error.as_ref().map(|e| format!(" (rms {:.4})", e.stats.rel_rms)).unwrap_or_default();
    say!(
        "relume: {} — {}{rms} in {:.1} ms",
        selection.method.label(),
        crate::report::error_phrase(&selection),
        timings.get("prefilter").unwrap_or(0.0)
    );
    let report = PrefilterReport {
        probe: args.probe.display().to_string(),
        probe_pixels: input.pixels.clone(),
        method: MethodReport::new(&selection, args.method.tolerance),
        ringing,
        preview_exposure: exposure.filter(|_| args.output.as_ref().is_some_and(|p| is_png(p))),
        memory: memory::MemoryReport::now(estimate.bytes, args.resources.limit()),
        timings_ms: timings,
        warnings,
    };
    match &args.report.report {
        Some(path) => outputs.write_json(path, &report)?,
        None if args.output.is_none() && args.sh_json.is_none() => {
            crate::report::print(&serde_json::to_string_pretty(&report)?)?
        }
        None => {}
    }
    outputs.commit()
}
