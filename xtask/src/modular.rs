//! `cargo xtask modular`: that every library crate stands on its own.
//!
//! - Each builds with no default features and with each feature alone; all features together
//!   are the default set, which clippy and the tests build.
//! - Each example runs and prints the lines it promises. The albedo, render and visibility
//!   examples print the same bytes whether built with rayon (`parallel`) or serially; they run
//!   the serial probe, prefilter and raster code too. The parallel builds are the workspace's,
//!   which the tests made already, so that no dependency builds twice for them.
//! - Nothing depends on the CLI, the prefilter crate pulls in no mesh loaders, and neither the
//!   raster, albedo nor render crate depends on the visibility crate or its BVH.
//! - Every dependency xtask shares with the workspace has the features the workspace's tests
//!   give it, so that CI, which builds xtask first, compiles it once.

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
    ("relume-capture", &["decode", "exif", "serde", "parallel"]),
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

/// The `cargo check` runs, each with what it checks: every crate with no default feature in
/// one run (no crate's dependency on another asks for a feature), every `parallel` feature in
/// one run (each turns on its dependencies' own, so together they are what each is alone), and
/// each format feature alone.
fn feature_sets() -> Vec<(String, Vec<String>)> {
    let all: Vec<String> = CRATES.iter().flat_map(|(k, _)| ["-p".to_string(), k.to_string()]).collect();
    let check = |rest: Vec<String>| -> Vec<String> {
        ["check", "-q", "--no-default-features"].iter().map(|s| s.to_string()).chain(rest).collect()
    };
    let parallel: Vec<String> = CRATES.iter().map(|(k, _)| format!("{k}/parallel")).collect();
    let mut sets = vec![
        ("no default features".to_string(), check(all.clone())),
        ("parallel".to_string(), check([all, vec!["--features".into(), parallel.join(",")]].concat())),
    ];
    for (krate, features) in CRATES {
        for f in features.iter().filter(|f| **f != "parallel") {
            let args = ["-p", krate, "--features", f].map(String::from).to_vec();
            sets.push((format!("{krate}: {f}"), check(args)));
        }
    }
    sets
}

/// Runs `f` on `args`, saying how long it took when `RELUME_TIMINGS` is set.
fn timed<T>(args: &[&str], f: fn(&[&str]) -> Result<T>) -> Result<T> {
    let start = std::time::Instant::now();
    let out = f(args)?;
    if std::env::var_os("RELUME_TIMINGS").is_some() {
        eprintln!("xtask: modular: {:.1} s for cargo {}", start.elapsed().as_secs_f64(), args.join(" "));
    }
    Ok(out)
}

/// Each example's executable, by name, from `cargo build --message-format=json` output.
fn executables(messages: &str) -> Result<std::collections::HashMap<String, std::path::PathBuf>> {
    let mut out = std::collections::HashMap::new();
    for line in messages.lines() {
        let v: serde_json::Value = serde_json::from_str(line).context("reading cargo's messages")?;
        let is_example = v["target"]["kind"].as_array().is_some_and(|k| k.iter().any(|k| k == "example"));
        if let (true, Some(name), Some(exe)) =
            (is_example, v["target"]["name"].as_str(), v["executable"].as_str())
        {
            out.insert(name.to_string(), exe.into());
        }
    }
    Ok(out)
}

/// What example `name` prints.
fn run_example(
    executables: &std::collections::HashMap<String, std::path::PathBuf>,
    name: &str,
) -> Result<String> {
    let exe = executables.get(name).with_context(|| format!("cargo built no example {name}"))?;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out =
        Command::new(exe).current_dir(root).output().with_context(|| format!("running {}", exe.display()))?;
    if !out.status.success() {
        bail!("example {name} failed:\n{}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Runs cargo on `args` in the workspace.
fn cargo(args: &[&str]) -> Result<std::process::Output> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    Command::new(&cargo).args(args).current_dir(root).output().with_context(|| format!("running {cargo}"))
}

/// As [`cargo_output`], failing on any warning too: clippy's `-D warnings` sees only the
/// default features, and code that only some feature sets use warns in the others.
fn cargo_without_warnings(args: &[&str]) -> Result<String> {
    let out = cargo(args)?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() || stderr.contains("warning") {
        bail!("cargo {} failed or warned:\n{stderr}", args.join(" "));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// What cargo prints on stdout for `args`, which must succeed.
fn cargo_output(args: &[&str]) -> Result<String> {
    let out = cargo(args)?;
    if !out.status.success() {
        bail!("cargo {} failed:\n{}", args.join(" "), String::from_utf8_lossy(&out.stderr));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Each package in xtask's build, with its features, that the workspace's test build does not
/// build with the same features: `cargo tree` prints a package once per feature set it builds.
fn features_apart() -> Result<Vec<String>> {
    let tree = |selection: &[&str]| -> Result<String> {
        let format = ["-q", "--prefix", "none", "-f", "{p} [{f}]"];
        cargo_output(&[&["tree"], selection, &format[..]].concat())
    };
    let ours = tree(&["-p", "xtask", "-e", "normal,build"])?;
    let tests = tree(&["--workspace", "-e", "normal,build,dev"])?;
    let package = |line: &str| line.trim_end_matches(" (*)").to_string();
    let built: std::collections::HashSet<String> = tests.lines().map(package).collect();
    let mut apart: Vec<String> = ours.lines().map(package).filter(|l| !built.contains(l)).collect();
    apart.sort();
    apart.dedup();
    Ok(apart)
}

pub fn run() -> Result<()> {
    let bar = indicatif::ProgressBar::new(feature_sets().len() as u64 + EXAMPLES.len() as u64 + 1);
    for (what, args) in feature_sets() {
        bar.set_message(what);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        timed(&args, cargo_without_warnings)?;
        bar.inc(1);
    }
    bar.set_message("examples");
    // The tests built every example with the workspace's features already; the serial ones
    // build together, as their dev-dependencies ask for the same features.
    let parallel =
        timed(&["build", "-q", "--workspace", "--examples", "--message-format=json"], cargo_output)?;
    let mut serial_build =
        vec!["build", "-q", "--no-default-features", "--examples", "--message-format=json"];
    for (krate, _, _, compare_serial) in EXAMPLES {
        if *compare_serial {
            serial_build.extend(["-p", krate]);
        }
    }
    let serial = timed(&serial_build, cargo_output)?;
    let (parallel, serial) = (executables(&parallel)?, executables(&serial)?);
    for (krate, example, expected, compare_serial) in EXAMPLES {
        bar.set_message(format!("{krate}: example {example}"));
        let printed = run_example(&parallel, example)?;
        if !printed.contains(expected) {
            bail!("{krate} example {example} should print {expected:?}; it printed:\n{printed}");
        }
        if *compare_serial {
            let alone = run_example(&serial, example)?;
            if printed != alone {
                bail!("{krate} example {example} prints differently in serial:\n{printed}\n---\n{alone}");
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
    let apart = features_apart()?;
    if !apart.is_empty() {
        bail!(
            "xtask builds these with other features than the workspace's tests do, so CI compiles \
             them twice; give them the same in xtask/Cargo.toml:\n{}",
            apart.join("\n")
        );
    }
    bar.inc(1);
    bar.finish_and_clear();
    eprintln!(
        "xtask: modular: {} crates in every feature set, {} examples, serial = parallel, dependency direction holds, xtask shares the tests' features",
        CRATES.len(),
        EXAMPLES.len()
    );
    Ok(())
}
