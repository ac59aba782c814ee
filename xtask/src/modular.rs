//! `cargo xtask modular`: that every library crate stands on its own.
//!
//! - Each builds with no default features and with each feature alone; all features together
//!   are the default set, which clippy and the tests build.
//! - Each example runs and prints the lines it promises. The albedo and render examples print
//!   the same bytes whether built with rayon (`parallel`) or serially; they run the serial
//!   probe, prefilter and raster code too.
//! - Nothing depends on the CLI, the prefilter crate pulls in no mesh loaders, and neither the
//!   raster, albedo nor render crate depends on the visibility crate or its BVH.

use std::process::Command;

use anyhow::{Context, Result, bail};

/// Each library crate and its features (besides `default`).
const CRATES: &[(&str, &[&str])] = &[
    ("relume-probe", &["exr", "hdr", "pfm", "ldr", "parallel"]),
    ("relume-prefilter", &["parallel"]),
    ("relume-raster", &["obj", "gltf", "parallel"]),
    ("relume-albedo", &["parallel"]),
    ("relume-render", &["parallel"]),
    ("relume-visibility", &["parallel"]),
];

/// Each crate's example, a line its output must contain (the values are deterministic), and
/// whether to compare it with a serial build. The albedo and render examples run the serial
/// probe, prefilter and raster code too, so their serial builds cover every crate.
const EXAMPLES: &[(&str, &str, &str, bool)] = &[
    ("relume-probe", "mirror_ball", "the mirror ball keeps 99.9% of the power", false),
    ("relume-prefilter", "sh_irradiance", "L00 = 3.5449 3.5449 4.2539", false),
    ("relume-raster", "uv_bake", "4096 triangles: 31744 texels covered", false),
    ("relume-albedo", "delight", "8064 covered texels: 8064 valid, 0 below the irradiance floor", true),
    ("relume-render", "relight", "brighter than the far side", true),
    (
        "relume-visibility",
        "box_shadow",
        "152 of the plane's texels lose more than half their light to the box",
        true,
    ),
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
        // All features are the default set, which clippy and the tests have built already.
        bar.inc(1);
    }
    for (krate, example, expected, compare_serial) in EXAMPLES {
        bar.set_message(format!("{krate}: example {example}"));
        let parallel = cargo_output(&["run", "-q", "-p", krate, "--example", example])?;
        if !parallel.contains(expected) {
            bail!("{krate} example {example} should print {expected:?}; it printed:\n{parallel}");
        }
        if *compare_serial {
            let serial =
                cargo_output(&["run", "-q", "-p", krate, "--no-default-features", "--example", example])?;
            if parallel != serial {
                bail!("{krate} example {example} prints differently in serial:\n{parallel}\n---\n{serial}");
            }
        }
        bar.inc(1);
    }
    bar.set_message("dependency direction");
    let dependents =
        cargo_output(&["tree", "-q", "--workspace", "-i", "relume-cli", "-e", "normal", "--prefix", "none"])?;
    if dependents.lines().filter(|l| !l.trim().is_empty()).count() != 1 {
        bail!("something depends on the CLI:\n{dependents}");
    }
    // Visibility is optional input to albedo and render, and the raster crate stays free of its BVH.
    let bans: [(&str, &[&str]); 5] = [
        ("relume-prefilter", &["gltf", "earcut"]),
        ("relume-probe", &["gltf", "earcut"]),
        ("relume-raster", &["obvhs"]),
        ("relume-albedo", &["relume-visibility", "obvhs"]),
        ("relume-render", &["relume-visibility", "obvhs"]),
    ];
    for (krate, banned) in bans {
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
        "xtask: modular: {} crates in every feature set, {} examples, serial = parallel, dependency direction holds",
        CRATES.len(),
        EXAMPLES.len()
    );
    Ok(())
}
