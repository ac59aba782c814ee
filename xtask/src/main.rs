//! Project automation, run as `cargo xtask <task>`.
//!
//! - `ci`: the whole check suite that CI runs: format, lints, tests, docs and `regress`.
//! - `regress [--bless]`: the end-to-end image comparisons of `tests/scenes/*.toml`.
//! - `chart`: the prefilter speed–accuracy chart, `docs/speed-accuracy.{svg,json}`.

use std::process::Command;

use anyhow::{Context, Result, bail};

mod chart;
mod regress;

fn main() -> Result<()> {
    let task = std::env::args().nth(1).unwrap_or_default();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    match task.as_str() {
        "ci" => ci(),
        "chart" => chart::run(&root),
        "regress" => regress::run(&root, std::env::args().any(|a| a == "--bless")),
        _ => {
            eprintln!(
                "usage: cargo xtask <task>\n\ntasks:\n  ci                 fmt --check, clippy -D warnings, test, doc, regress\n  regress [--bless]  end-to-end image comparisons (tests/scenes)\n  chart              docs/speed-accuracy.svg"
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
    cargo(&["fmt", "--all", "--", "--check"], &[])?;
    cargo(&["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"], &[])?;
    cargo(&["test", "--workspace"], &[])?;
    cargo(&["doc", "--workspace", "--no-deps"], &[("RUSTDOCFLAGS", "-D warnings")])?;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    regress::run(&root, false)?;
    eprintln!("xtask: ci passed");
    Ok(())
}
