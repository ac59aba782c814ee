//! `cargo xtask chart`: every prefilter method over a sweep of its parameters, on the probes in
//! `../shared/data`, timed in-process and measured against full-resolution exact quadrature.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use relume_prefilter::metrics::{compare, fibonacci};
use relume_prefilter::{
    ExactIrradiance, HybridParams, Irradiance, McLookup, McParams, McSampling, Method, Remainder, Window,
    auto, build,
};
use relume_probe::io::{self, ReadOptions};
use relume_probe::{Direction, Mapping, Probe, Rotation};
use serde_json::{Value, json};

/// Normals evaluated per timed run: a 64×32 irradiance map.
const TIMED_NORMALS: usize = 64 * 32;
/// Directions the error is measured on.
const VALIDATION: usize = 256;
/// Timed runs per configuration; the median is kept.
const RUNS: usize = 3;

const PROBES: [(&str, bool); 6] = [
    ("polyhaven_1k/venice_sunset_1k.hdr", true),
    ("polyhaven_1k/kiara_1_dawn_1k.hdr", false),
    ("polyhaven_1k/studio_small_03_1k.hdr", false),
    ("polyhaven_1k/adams_place_bridge_1k.hdr", false),
    ("polyhaven_1k/empty_warehouse_01_1k.hdr", false),
    ("polyhaven_1k/dikhololo_night_1k.hdr", false),
];

fn sweep() -> Vec<Method> {
    let mut out = Vec::new();
    for order in 1..=8 {
        for window in Window::ALL {
            out.push(Method::Sh { order, window });
        }
    }
    for samples in [16, 64, 256, 1024, 4096] {
        for (sampling, lookup) in [
            (McSampling::Cosine, McLookup::Point),
            (McSampling::Cosine, McLookup::Filtered),
            (McSampling::Mis, McLookup::Point),
        ] {
            out.push(Method::Mc(McParams { samples, sampling, lookup, ..McParams::default() }));
        }
    }
    for level in 0..=5 {
        out.push(Method::Exact { level });
    }
    for remainder in [Remainder::Sh(2), Remainder::Sh(4), Remainder::Exact(4), Remainder::Exact(3)] {
        out.push(Method::Hybrid(HybridParams { remainder, ..HybridParams::default() }));
    }
    out
}

fn grid_normals() -> Vec<Direction> {
    let g = relume_probe::Geometry::new(Mapping::LatLong, 64, 32).expect("64x32 is a lat-long size");
    (0..TIMED_NORMALS).filter_map(|i| g.pixel_direction(i % 64, i / 64)).collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Times `make` (build and evaluate the timed normals) and measures the evaluator it returns.
fn measure(
    make: &dyn Fn() -> Result<Box<dyn Irradiance>>,
    timed: &[Direction],
    validation: &[Direction],
    reference: &[[f32; 3]],
) -> Result<(f64, relume_prefilter::metrics::ErrorStats)> {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..RUNS {
        let t = Instant::now();
        let e = make()?;
        let _ = e.eval_batch(timed);
        times.push(t.elapsed().as_secs_f64());
        last = Some(e);
    }
    let e = last.context("no run")?;
    Ok((median(times), compare(&e.eval_batch(validation), reference)))
}

pub fn run(root: &Path) -> Result<()> {
    let data = root.join("../shared/data/probes");
    if !data.exists() {
        bail!("{} is not here: the chart measures the shared probes", data.display());
    }
    let timed = grid_normals();
    let validation = fibonacci(VALIDATION);
    let mut rows = Vec::new();
    for (rel, sun) in PROBES {
        let path = data.join(rel);
        let loaded =
            io::read_image(&path, &ReadOptions::default()).with_context(|| path.display().to_string())?;
        let probe = Probe::new(loaded.image, Mapping::LatLong, Rotation::IDENTITY)?;
        let name = Path::new(rel).file_stem().and_then(|s| s.to_str()).unwrap_or(rel).to_string();
        eprintln!("xtask chart: {name}");
        let reference = ExactIrradiance::new(&probe, 0)?.eval_batch(&validation);
        let mut entries: Vec<(String, Method, Option<f64>)> =
            sweep().into_iter().map(|m| (m.name().to_string(), m, None)).collect();
        for t in [0.05, 0.02, 0.01, 0.005] {
            entries.push(("auto".into(), Method::Exact { level: 0 }, Some(t)));
        }
        for (family, method, tolerance) in entries {
            let make = |p: &Probe| -> Result<Box<dyn Irradiance>> {
                Ok(match tolerance {
                    Some(t) => auto::choose(p, t, &validation, TIMED_NORMALS)?.irradiance,
                    None => build(p, &method)?,
                })
            };
            let (seconds, error) = measure(&|| make(&probe), &timed, &validation, &reference)?;
            let label = match tolerance {
                Some(t) => format!("auto tolerance={t}"),
                None => method.label(),
            };
            eprintln!("  {label:<55} {:9.2} ms  rel_max {:.4}", seconds * 1e3, error.rel_max);
            rows.push(json!({
                "probe": name, "sun": sun, "method": family, "label": label,
                "time_ms": seconds * 1e3, "rel_max": error.rel_max, "rel_rms": error.rel_rms,
                "norm_max": error.norm_max, "norm_rms": error.norm_rms,
            }));
        }
    }
    let doc = json!({
        "what": "every relume prefilter method: median in-process time of build + 64x32 evaluations, and error against exact quadrature at level 0 on 256 Fibonacci directions (docs/methods.md)",
        "runs": RUNS, "timed_normals": TIMED_NORMALS, "validation_directions": VALIDATION,
        "results": rows,
    });
    let docs = root.join("docs");
    std::fs::write(docs.join("speed-accuracy.json"), serde_json::to_string_pretty(&doc)?)?;
    replot(root)?;
    eprintln!("xtask chart: wrote docs/speed-accuracy.svg and docs/speed-accuracy.json");
    Ok(())
}

/// Draws `docs/speed-accuracy.svg` from the measured `docs/speed-accuracy.json` and the peers
/// of `docs/peers.json`, measuring nothing (`cargo xtask chart --replot`).
pub fn replot(root: &Path) -> Result<()> {
    let docs = root.join("docs");
    let read = |name: &str| -> Result<Value> {
        let path = docs.join(name);
        let text = std::fs::read_to_string(&path).with_context(|| path.display().to_string())?;
        Ok(serde_json::from_str(&text)?)
    };
    let (measured, peers) = (read("speed-accuracy.json")?, read("peers.json")?);
    let rows = measured["results"].as_array().context("speed-accuracy.json: no results")?;
    let peers = peers["peers"].as_array().context("peers.json: no peers")?;
    crate::speed_plot::plot(rows, peers, &docs.join("speed-accuracy.svg"))
}
