//! `cargo xtask delight-chart`: `relume delight` on Spot at 512² to 8192², with and without
//! visibility, timed as a whole process with its peak resident memory (`/usr/bin/time`), into
//! `docs/delight-scaling.{json,svg}`. Needs `../shared/data` and a release build of the CLI.

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use plotters::prelude::*;
use relume_probe::HdrImage;
use relume_probe::io::{WriteOptions, write_image};
use serde_json::{Value, json};

const SIZES: [usize; 5] = [512, 1024, 2048, 4096, 8192];
const MODES: [&str; 2] = ["off", "auto"];

/// Draws `docs/delight-scaling.svg` again from its JSON, measuring nothing.
pub fn replot(root: &Path) -> Result<()> {
    let docs = root.join("docs");
    let text = std::fs::read_to_string(docs.join("delight-scaling.json"))?;
    let doc: Value = serde_json::from_str(&text)?;
    let rows = doc["results"].as_array().context("delight-scaling.json: no results")?;
    plot(rows, &docs.join("delight-scaling.svg"))
}

pub fn run(root: &Path) -> Result<()> {
    let data = root.join("../shared/data");
    let (mesh, probe) =
        (data.join("meshes/spot/spot_triangulated.obj"), data.join("probes/pmndrs_512/apartment.exr"));
    if !mesh.exists() || !probe.exists() {
        bail!(
            "{} or {} is not here: the chart measures Spot under a shared probe",
            mesh.display(),
            probe.display()
        );
    }
    crate::cargo(&["build", "--release", "-q", "-p", "relume-cli"], &[])?;
    let bin = root.join("target/release/relume");
    let work = root.join("target/delight-chart");
    std::fs::create_dir_all(&work)?;
    let mut rows = Vec::new();
    for n in SIZES {
        // Delighting costs the same whatever the texture shows: a constant one will do.
        let radiance = work.join(format!("radiance_{n}.pfm"));
        write_image(&radiance, &HdrImage::filled(n, n, [0.4, 0.35, 0.3]), &WriteOptions::default())?;
        for mode in MODES {
            let (seconds, kib) =
                timed(&bin, &[&mesh, &radiance, &probe], mode, &work.join(format!("albedo_{n}_{mode}.exr")))?;
            eprintln!(
                "xtask delight-chart: {n}² visibility {mode}: {seconds:.2} s, {:.0} MiB",
                kib as f64 / 1024.0
            );
            rows.push(
                json!({ "size": n, "visibility": mode, "seconds": seconds, "peak_mib": kib as f64 / 1024.0 }),
            );
        }
        let _ = std::fs::remove_file(&radiance);
    }
    let doc = json!({
        "what": "relume delight on Spot (spot_triangulated.obj) under pmndrs apartment.exr: whole-process wall time and peak resident memory from /usr/bin/time, one run each on this 2-core machine",
        "results": rows,
    });
    let docs = root.join("docs");
    std::fs::write(docs.join("delight-scaling.json"), serde_json::to_string_pretty(&doc)?)?;
    plot(&rows, &docs.join("delight-scaling.svg"))?;
    eprintln!("xtask delight-chart: wrote docs/delight-scaling.svg and .json");
    Ok(())
}

/// One delight run's wall seconds and peak resident KiB.
fn timed(bin: &Path, [mesh, radiance, probe]: &[&PathBuf; 3], mode: &str, out: &Path) -> Result<(f64, u64)> {
    let o = Command::new("/usr/bin/time")
        .args(["-f", "%e %M"])
        .arg(bin)
        .args(["delight", "--mesh"])
        .arg(mesh)
        .arg("--radiance")
        .arg(radiance)
        .arg("--probe")
        .arg(probe)
        .args(["--visibility", mode, "--max-memory", "20G", "-o"])
        .arg(out)
        .output()
        .context("run /usr/bin/time")?;
    let err = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() {
        bail!("delight failed: {err}");
    }
    let last = err.lines().last().unwrap_or("");
    let mut parts = last.split_whitespace();
    let seconds: f64 = parts.next().context("no time")?.parse()?;
    let kib: u64 = parts.next().context("no memory")?.parse()?;
    let _ = std::fs::remove_file(out);
    Ok((seconds, kib))
}

fn plot(rows: &[Value], path: &Path) -> Result<()> {
    let root = SVGBackend::new(path, (1000, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 2));
    let get = |r: &Value, k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    for (area, (key, what)) in
        panels.iter().zip([("seconds", "seconds (log)"), ("peak_mib", "peak memory, MiB (log)")])
    {
        let values: Vec<f64> = rows.iter().map(|r| get(r, key)).collect();
        let (lo, hi) = values.iter().fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(*v), b.max(*v)));
        let mut chart = ChartBuilder::on(area)
            .caption(format!("relume delight, Spot: {what}"), ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (362.0f64..11585.0).log_scale().with_key_points(SIZES.iter().map(|&n| n as f64).collect()),
                ((lo * 0.7)..(hi * 1.4)).log_scale(),
            )?;
        // Only the measured sizes are labelled; the log scale's own ticks crowd at the top.
        let side = |v: &f64| {
            SIZES
                .iter()
                .find(|&&n| (v / n as f64 - 1.0).abs() < 0.02)
                .map_or(String::new(), |n| format!("{n}²"))
        };
        chart.configure_mesh().x_desc("texture size (log)").y_desc(what).x_label_formatter(&side).draw()?;
        for (mode, colour, name) in [
            ("off", BLUE, "--visibility off (the paper's model)"),
            ("auto", RED, "--visibility auto, interreflection captured (the defaults)"),
        ] {
            let xy: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r["visibility"] == mode)
                .map(|r| (get(r, "size"), get(r, key)))
                .collect();
            chart
                .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(2)))?
                .label(name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            chart.draw_series(xy.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .border_style(BLACK.mix(0.3))
            .draw()?;
    }
    root.present()?;
    Ok(())
}
