//! Project automation, run as `cargo xtask <task>`.
//!
//! - `ci`: the whole check suite that CI runs: format, lints, tests, docs and `regress`.
//! - `regress [--bless]`: the end-to-end image comparisons of `tests/scenes/*.toml`.
//! - `modular`: every crate alone: each feature set builds, each example prints what it should,
//!   serial and parallel builds agree, and the dependency direction holds.
//! - `chart [--replot]`: the prefilter speed–accuracy chart, `docs/speed-accuracy.{svg,json}`;
//!   `--replot` draws it again from the measured JSON and `docs/peers.json`.
//! - `delight-chart`: delight's time and peak memory against texture size,
//!   `docs/delight-scaling.{svg,json}`.
//! - `targets`: the whole-process speed targets, measured in interleaved rounds, with a verdict
//!   each, `target/targets/report.md`.

use std::process::Command;

use anyhow::{Context, Result, bail};

mod chart;
mod delight_chart;
mod modular;
mod regress;
mod speed_plot;
mod targets;

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    match task.as_str() {
        "ci" => ci(),
        "chart" if std::env::args().any(|a| a == "--replot") => chart::replot(&root),
        "chart" => chart::run(&root),
        "delight-chart" if std::env::args().any(|a| a == "--replot") => delight_chart::replot(&root),
        "delight-chart" => delight_chart::run(&root),
        "regress" => regress::run(&root, std::env::args().any(|a| a == "--bless")),
        "modular" => modular::run(),
        "targets" => targets::run(&root),
        _ => {
            eprintln!(
                "usage: cargo xtask <task>\n\ntasks:\n  ci                 fmt --check, clippy -D warnings, test, doc, regress\n  regress [--bless]  end-to-end image comparisons (tests/scenes)\n  modular            feature sets, examples, dependency direction\n  chart [--replot]   docs/speed-accuracy.svg (--replot: from the measured .json, measuring nothing)\n  delight-chart [--replot]  docs/delight-scaling.svg: delight time and memory, 512² to 8192²\n  targets            the speed targets as whole processes, each with its verdict"
            );
            bail!("unknown task {task:?}")
        }
    }
}

/// Runs `cargo` with `args` in the workspace root, failing on a non-zero exit.
pub fn cargo(args: &[&str], env: &[(&str, &str)]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    eprintln!("xtask: cargo {}", args.join(" "));
    let status = Command::new(&cargo)
        .args(args)
        .current_dir(&root)
        .envs(env.iter().copied())
        .status()
        .with_context(|| format!("could not run {cargo}"))?;
    if !status.success() {
        bail!("cargo {} failed with {status}", args.join(" "));
    }
    Ok(())
}

fn ci() -> Result<()> {
    let start = std::time::Instant::now();
    let lap = |what: &str| eprintln!("xtask: {what} done at {:.0} s", start.elapsed().as_secs_f64());
    cargo(&["fmt", "--all", "--", "--check"], &[])?;
    cargo(&["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"], &[])?;
    lap("clippy");
    cargo(&["test", "--workspace"], &[])?;
    lap("tests");
    cargo(&["doc", "--workspace", "--no-deps"], &[("RUSTDOCFLAGS", "-D warnings")])?;
    lap("docs");
    modular::run()?;
    lap("modular");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    regress::run(&root, false)?;
    lap("regress");
    eprintln!("xtask: ci passed");
    Ok(())
}
