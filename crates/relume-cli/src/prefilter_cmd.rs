//! `relume prefilter`: diffuse irradiance by any method, with its measured error.

use std::time::Instant;

use anyhow::{Context, Result};
use relume_prefilter::error::{ErrorStats, fibonacci, measure};
use relume_prefilter::{
    ExactIrradiance, HybridParams, Irradiance, McLookup, McParams, McSampling, Method, Remainder, Window,
    auto, bake, build, sh,
};
use relume_probe::io::{self, WriteOptions};
use relume_probe::{Direction, Mapping};
use serde_json::{Value, json};

use crate::args::{LookupArg, MethodArg, MethodArgs, PrefilterArgs, RemainderArg, SamplingArg, WindowArg};
use crate::probe_cmd::{self, BadPixelPolicy};
use crate::report::write_json;

/// Directions on which errors are estimated: enough for a stable maximum, few enough to be fast.
const VALIDATION: usize = 256;
/// Directions on which SH negativity is measured.
const NEGATIVITY: usize = 4096;

/// The method the flags describe, for every method but `auto`.
pub fn method_from_args(args: &MethodArgs) -> Option<Method> {
    let window = match args.window {
        WindowArg::None => Window::None,
        WindowArg::Hann => Window::Hann,
        WindowArg::Lanczos => Window::Lanczos,
        WindowArg::Gauss => Window::Gauss,
    };
    Some(match args.method {
        MethodArg::Exact => Method::Exact { level: args.level },
        MethodArg::Sh => Method::Sh { order: args.order, window },
        MethodArg::Mc => Method::Mc(McParams {
            samples: args.samples,
            sampling: match args.sampling {
                SamplingArg::Cosine => McSampling::Cosine,
                SamplingArg::Mis => McSampling::Mis,
            },
            lookup: match args.lookup {
                LookupArg::Point => McLookup::Point,
                LookupArg::Filtered => McLookup::Filtered,
            },
            ..McParams::default()
        }),
        MethodArg::Hybrid => Method::Hybrid(HybridParams {
            remainder: match args.remainder {
                RemainderArg::Sh => Remainder::Sh(args.order),
                RemainderArg::Exact => Remainder::Exact(args.level),
            },
            max_sources: args.sources,
            threshold: args.threshold,
        }),
        MethodArg::Table => Method::Table { level: args.level, face: args.face },
        MethodArg::Auto => return None,
    })
}

pub fn params_json(method: &Method) -> Value {
    Value::Object(method.params().into_iter().map(|(k, v)| (k.to_string(), Value::String(v))).collect())
}

pub fn error_json(e: &ErrorStats) -> Value {
    json!({"rel_rms": e.rel_rms, "rel_max": e.rel_max, "norm_rms": e.norm_rms, "norm_max": e.norm_max,
           "counted": e.counted, "excluded": e.excluded})
}

/// What the error estimates were measured against.
fn reference_json(level: u32, seconds: f64) -> Value {
    json!({"method": "hybrid", "remainder": format!("exact{level}"), "sources": "exact, 4x4 sub-pixel",
           "ms": seconds * 1e3})
}

/// An irradiance evaluator chosen from the command line, with its estimated error.
pub struct Selection {
    pub method: Method,
    pub irradiance: Box<dyn Irradiance>,
    pub error: ErrorStats,
    /// Report fields: `reference`, and `tried` for auto.
    pub extra: serde_json::Map<String, Value>,
    pub warnings: Vec<String>,
}

/// Builds the method `args` name, or lets `auto` choose one for `expected_normals` normals,
/// and estimates its error on `validation` against exact quadrature.
pub fn select(
    probe: &relume_probe::Probe,
    args: &MethodArgs,
    validation: &[Direction],
    expected_normals: usize,
) -> Result<Selection> {
    let mut warnings: Vec<String> = Vec::new();
    let mut extra = serde_json::Map::new();
    let (method, irradiance, error): (Method, Box<dyn Irradiance>, ErrorStats) = match method_from_args(args)
    {
        None => {
            let choice = auto::choose(probe, args.tolerance, validation, expected_normals)?;
            if !choice.meets_tolerance {
                warnings.push(format!(
                    "no method met the tolerance {}: fell back to {} (estimated max relative error {:.4})",
                    args.tolerance,
                    choice.chosen.method.label(),
                    choice.chosen.error.rel_max
                ));
            }
            let tried: Vec<Value> = choice
                .tried
                .iter()
                .map(|t| {
                    json!({"method": t.method.name(), "params": params_json(&t.method), "estimated_error": error_json(&t.error),
                           "build_ms": t.build_seconds * 1e3, "eval_us_per_normal": t.eval_seconds_per_normal * 1e6})
                })
                .collect();
            extra.insert("tried".into(), Value::Array(tried));
            extra
                .insert("reference".into(), reference_json(choice.reference_level, choice.reference_seconds));
            (choice.chosen.method.clone(), choice.irradiance, choice.chosen.error)
        }
        Some(method) => {
            let irradiance = build(probe, &method)?;
            let t = Instant::now();
            let reference = auto::reference(probe)?.eval_batch(validation);
            let seconds = t.elapsed().as_secs_f64();
            extra.insert("reference".into(), reference_json(auto::reference_level(probe), seconds));
            let error = measure(irradiance.as_ref(), validation, &reference);
            if error.rel_max > args.tolerance {
                warnings.push(format!(
                    "{} misses the tolerance {}: estimated max relative error {:.4} (rms {:.4})",
                    method.label(),
                    args.tolerance,
                    error.rel_max,
                    error.rel_rms
                ));
            }
            (method, irradiance, error)
        }
    };
    Ok(Selection { method, irradiance, error, extra, warnings })
}

/// `relume prefilter`
pub fn run(args: &PrefilterArgs) -> Result<()> {
    let t_start = Instant::now();
    let input = probe_cmd::load(&args.probe, &args.input, BadPixelPolicy::Reject)?;
    probe_cmd::report_warnings(&input);
    for out in [&args.output, &args.sh_json, &args.report].into_iter().flatten() {
        probe_cmd::refuse_overwrite(out, &input.files)?;
    }
    let probe = &input.probe;
    let to = Mapping::from(args.to);
    let (w, h) = match &args.size {
        Some(s) => probe_cmd::parse_size(s, to)?,
        None => to.size_for(if to == Mapping::LatLong { 128 } else { 64 }),
    };
    let t_load = t_start.elapsed();

    let t0 = Instant::now();
    let validation = fibonacci(VALIDATION);
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message("prefiltering");
    bar.enable_steady_tick(std::time::Duration::from_millis(100));
    let Selection { method, irradiance, error, mut extra, mut warnings } =
        select(probe, &args.method, &validation, w * h)?;
    // Negativity and ringing, for methods whose series can go negative.
    let mut negative_fraction = 0.0;
    let dirs = fibonacci(NEGATIVITY);
    if let Some(neg) = irradiance.negativity(&dirs) {
        negative_fraction = neg.negative_fraction;
        let exact_min = ExactIrradiance::new(probe, auto::reference_level(probe).max(4))?
            .eval_batch(&dirs)
            .iter()
            .map(|e| relume_probe::luminance(*e) as f64)
            .fold(f64::INFINITY, f64::min);
        let undershoot = if exact_min > 0.0 { (exact_min - neg.min) / exact_min } else { 0.0 };
        extra.insert("min_irradiance".into(), json!(neg.min));
        extra.insert("exact_min_irradiance".into(), json!(exact_min));
        let name = method.label();
        if neg.negative_fraction > 0.0 {
            warnings.push(format!(
                "{name} rings: E is negative over {:.2}% of the sphere (minimum luminance {:.4}); evaluation clamps it to 0",
                100.0 * neg.negative_fraction,
                neg.min
            ));
        } else if undershoot > args.method.tolerance && error.rel_max > args.method.tolerance {
            warnings.push(format!(
                "{name} rings: its minimum E/π undershoots the exact minimum by {:.1}%, a sign of compact bright sources (try --method hybrid)",
                100.0 * undershoot
            ));
        }
    }
    if !irradiance.sources().is_empty() {
        let sources: Vec<Value> = irradiance
            .sources()
            .iter()
            .map(|s| json!({"direction": [s.direction.x(), s.direction.y(), s.direction.z()], "solid_angle": s.solid_angle, "power": s.power, "pixels": s.pixels}))
            .collect();
        extra.insert("sources".into(), Value::Array(sources));
    }
    let image = args.output.as_ref().map(|_| bake(irradiance.as_ref(), to, w, h)).transpose()?;
    bar.finish_and_clear();
    let t_prefilter = t0.elapsed();

    let t0 = Instant::now();
    if let (Some(path), Some(image)) = (&args.output, &image) {
        io::write_image(path, image, &WriteOptions { mapping: Some(to), ..WriteOptions::default() })
            .with_context(|| format!("{}: writing the irradiance map", path.display()))?;
    }
    if let Some(path) = &args.sh_json {
        let order = args.method.order;
        let coefficients = sh::project_probe(probe, order)?;
        write_json(
            path,
            &json!({"order": order, "convention": "ramamoorthi-hanrahan", "coefficients": coefficients}),
        )?;
    }
    let t_write = t0.elapsed();
    let clamps = irradiance.clamp_count();
    if clamps > 0 {
        warnings.push(format!("{clamps} evaluations clamped a negative E to 0"));
    }
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    let mut report = json!({
        "probe": args.probe.display().to_string(),
        "method": method.name(),
        "params": params_json(&method),
        "tolerance": args.method.tolerance,
        "timings_ms": {"load": ms(t_load), "prefilter": ms(t_prefilter), "write": ms(t_write), "total": ms(t_start.elapsed())},
        "estimated_error": error_json(&error),
        "negative_fraction": negative_fraction,
        "clamped_evaluations": clamps,
        "warnings": warnings,
    });
    crate::report::finish(&mut report, extra, &warnings);
    eprintln!(
        "relume: {} — estimated max relative error {:.4} (rms {:.4}) in {:.1} ms",
        method.label(),
        error.rel_max,
        error.rel_rms,
        ms(t_prefilter)
    );
    if let Some(path) = &args.report {
        write_json(path, &report)?;
    } else if args.output.is_none() && args.sh_json.is_none() {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}
