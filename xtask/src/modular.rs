//! `cargo xtask modular`: that every library crate stands on its own.
//!
//! - Each builds with no default features, with each feature alone, and with all of them.
//! - Each example runs, prints the lines it promises, and prints the same bytes whether the
//!   crate is built with rayon (`parallel`) or serially.
//! - Nothing depends on the CLI, and the prefilter crate pulls in no mesh loaders.

use std::process::Command;

use anyhow::{Context, Result, bail};

/// Each library crate and its features (besides `default`).
const CRATES: &[(&str, &[&str])] = &[
    ("relume-probe", &["exr", "hdr", "pfm", "ldr", "parallel"]),
    ("relume-prefilter", &["parallel"]),
    ("relume-raster", &["obj", "gltf", "parallel"]),
    ("relume-albedo", &["parallel"]),
    ("relume-render", &["parallel"]),
];

/// Each crate's example, and a line its output must contain (the values are deterministic).
const EXAMPLES: &[(&str, &str, &str)] = &[
    ("relume-probe", "mirror_ball", "the mirror ball keeps 99.9% of the power"),
    ("relume-prefilter", "sh_irradiance", "L00 = 3.5449 3.5449 4.2539"),
    ("relume-raster", "uv_bake", "4096 triangles: 31744 texels covered"),
    ("relume-albedo", "delight", "8064 covered texels: 8064 valid, 0 below the irradiance floor"),
    ("relume-render", "relight", "brighter than the far side"),
];

fn cargo_output(args: &[&str]) -> Result<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(&cargo)
        .args(args)
        .current_dir(root)
        .output()
        .with_context(|| format!("running {cargo}"))?;
    if !out.status.success() {
        bail!("cargo {} failed:\n{}", args.join(" "), String::from_utf8_lossy(&out.stderr));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

pub fn run() -> Result<()> {
    let bar = indicatif::ProgressBar::new(
        CRATES.iter().map(|(_, f)| f.len() as u64 + 2).sum::<u64>() + EXAMPLES.len() as u64 + 1,
    );
    for (krate, features) in CRATES {
        bar.set_message(format!("{krate}: feature sets"));
        cargo_output(&["check", "-q", "-p", krate, "--no-default-features"])?;
        bar.inc(1);
        for f in *features {
            cargo_output(&["check", "-q", "-p", krate, "--no-default-features", "--features", f])?;
            bar.inc(1);
        }
        cargo_output(&["check", "-q", "-p", krate, "--all-features"])?;
        bar.inc(1);
    }
    for (krate, example, expected) in EXAMPLES {
        bar.set_message(format!("{krate}: example {example}"));
        let parallel = cargo_output(&["run", "-q", "-p", krate, "--example", example])?;
        let serial =
            cargo_output(&["run", "-q", "-p", krate, "--no-default-features", "--example", example])?;
        if !parallel.contains(expected) {
            bail!("{krate} example {example} should print {expected:?}; it printed:\n{parallel}");
        }
        if parallel != serial {
            bail!("{krate} example {example} prints differently in serial:\n{parallel}\n---\n{serial}");
        }
        bar.inc(1);
    }
    bar.set_message("dependency direction");
    let dependents =
        cargo_output(&["tree", "-q", "--workspace", "-i", "relume-cli", "-e", "normal", "--prefix", "none"])?;
    if dependents.lines().filter(|l| !l.trim().is_empty()).count() != 1 {
        bail!("something depends on the CLI:\n{dependents}");
    }
    for (krate, banned) in [("relume-prefilter", ["gltf", "tobj"]), ("relume-probe", ["gltf", "tobj"])] {
        let tree = cargo_output(&["tree", "-q", "-p", krate, "-e", "normal", "--prefix", "none"])?;
        for b in banned {
            if tree.lines().any(|l| l.starts_with(&format!("{b} "))) {
                bail!("{krate} depends on {b}:\n{tree}");
            }
        }
    }
    bar.inc(1);
    bar.finish_and_clear();
    eprintln!(
        "xtask: modular: {} crates in every feature set, {} examples serial = parallel, dependency direction holds",
        CRATES.len(),
        EXAMPLES.len()
    );
    Ok(())
}
