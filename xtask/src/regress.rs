//! `cargo xtask regress`: end-to-end image comparisons. Each scene in `tests/scenes/*.toml` runs
//! the `relume` binary as a black box and compares what it wrote with a reference: a file another
//! tool wrote (`{data}`), a golden in `tests/golden/` made by a slow, independent path, or a
//! closed form the scene generates. `--bless` rewrites the goldens by each scene's `bless` steps.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use relume_probe::io::{self, ReadOptions, WriteOptions};
use relume_probe::{Geometry, HdrImage, Mapping};
use serde::Deserialize;

/// A scene file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Scene {
    description: String,
    /// Paths under `../shared/data` the scene reads; without them it is skipped.
    #[serde(default)]
    needs: Vec<String>,
    #[serde(default)]
    generate: Vec<Generate>,
    #[serde(default)]
    run: Vec<Step>,
    #[serde(default)]
    compare: Vec<Compare>,
    /// How the goldens this scene reads are made from independent truth.
    #[serde(default)]
    bless: Vec<Step>,
}

/// Inputs the scene writes itself before running anything.
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum Generate {
    /// An image of one colour.
    Constant { path: String, size: [usize; 2], value: [f32; 3] },
    /// A lat-long mask, white where the direction's z is at least `min_z`.
    LatlongMask { path: String, size: [usize; 2], min_z: f32 },
    /// An image box-filtered down by `factor`.
    Downsample { input: String, factor: usize, path: String },
}

/// One command: `relume` unless `program` says `cargo`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Step {
    #[serde(default)]
    program: Program,
    args: Vec<String>,
    #[serde(default)]
    env: Vec<[String; 2]>,
}

#[derive(Deserialize, Default, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum Program {
    #[default]
    Relume,
    Cargo,
}

/// The typed tolerances of one comparison, on the relative error |a − r| / max(r, 1% of the
/// reference's mean), per pixel and channel.
#[derive(Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct Tolerance {
    /// Bound on the mean.
    mean_rel: f64,
    /// Which percentile `percentile_rel` bounds.
    percentile: f64,
    /// Bound on that percentile.
    percentile_rel: f64,
    /// Bound on the maximum.
    max_rel: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Compare {
    name: String,
    actual: String,
    reference: String,
    /// Only pixels where this image's luminance is above `mask_above` count.
    mask: Option<String>,
    #[serde(default)]
    mask_above: f32,
    /// Box-filter both images down by this factor first.
    #[serde(default = "one")]
    downsample: usize,
    #[serde(flatten)]
    tolerance: Tolerance,
}

fn one() -> usize {
    1
}

/// Where the placeholders point.
struct Places {
    data: PathBuf,
    out: PathBuf,
    golden: PathBuf,
}

impl Places {
    fn expand(&self, text: &str) -> String {
        text.replace("{data}", &self.data.display().to_string())
            .replace("{out}", &self.out.display().to_string())
            .replace("{golden}", &self.golden.display().to_string())
    }
}

fn read(path: &Path) -> Result<HdrImage> {
    Ok(io::read_image(path, &ReadOptions::default())
        .with_context(|| format!("{}: reading", path.display()))?
        .image)
}

fn downsample(image: &HdrImage, factor: usize) -> HdrImage {
    if factor <= 1 {
        return image.clone();
    }
    let (w, h) = (image.width() / factor, image.height() / factor);
    HdrImage::from_fn(w.max(1), h.max(1), |x, y| {
        let mut sum = [0.0f32; 3];
        for dy in 0..factor {
            for dx in 0..factor {
                let p = image
                    .get((x * factor + dx).min(image.width() - 1), (y * factor + dy).min(image.height() - 1));
                for c in 0..3 {
                    sum[c] += p[c];
                }
            }
        }
        sum.map(|s| s / (factor * factor) as f32)
    })
}

fn generate(g: &Generate, places: &Places) -> Result<()> {
    let (path, image) = match g {
        Generate::Constant { path, size, value } => (path, HdrImage::filled(size[0], size[1], *value)),
        Generate::LatlongMask { path, size, min_z } => {
            let geometry = Geometry::new(Mapping::LatLong, size[0], size[1])?;
            let image = HdrImage::from_fn(size[0], size[1], |x, y| {
                let keep = geometry.pixel_direction(x, y).is_some_and(|d| d.z() >= *min_z);
                [if keep { 1.0 } else { 0.0 }; 3]
            });
            (path, image)
        }
        Generate::Downsample { input, factor, path } => {
            (path, downsample(&read(Path::new(&places.expand(input)))?, *factor))
        }
    };
    let path = PathBuf::from(places.expand(path));
    io::write_image(&path, &image, &WriteOptions::default())
        .with_context(|| format!("{}: writing", path.display()))?;
    Ok(())
}

fn run_step(step: &Step, places: &Places, relume: &Path, root: &Path) -> Result<()> {
    let args: Vec<String> = step.args.iter().map(|a| places.expand(a)).collect();
    let program = match step.program {
        Program::Relume => relume.to_path_buf(),
        Program::Cargo => PathBuf::from(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into())),
    };
    let output = Command::new(&program)
        .args(&args)
        .current_dir(root)
        .envs(step.env.iter().map(|[k, v]| (k.as_str(), v.as_str())))
        .output()
        .with_context(|| format!("could not run {}", program.display()))?;
    if !output.status.success() {
        bail!(
            "{} {} failed with {}:\n{}",
            program.display(),
            args.join(" "),
            output.status,
            String::from_utf8_lossy(&output.stderr)
        );
    }
    Ok(())
}

/// One metric's outcome.
struct Row {
    scene: String,
    compare: String,
    metric: String,
    value: f64,
    tolerance: f64,
}

impl Row {
    fn pass(&self) -> bool {
        self.value <= self.tolerance
    }
}

/// Compares two images and writes the actual, reference and difference previews.
fn compare(c: &Compare, places: &Places, scene: &str, rows: &mut Vec<Row>) -> Result<()> {
    let actual = downsample(&read(Path::new(&places.expand(&c.actual)))?, c.downsample);
    let reference = downsample(&read(Path::new(&places.expand(&c.reference)))?, c.downsample);
    if (actual.width(), actual.height()) != (reference.width(), reference.height()) {
        bail!(
            "{}: the actual image is {}x{} but the reference is {}x{}",
            c.name,
            actual.width(),
            actual.height(),
            reference.width(),
            reference.height()
        );
    }
    let mask = match &c.mask {
        Some(m) => {
            let m = read(Path::new(&places.expand(m)))?;
            let binary = HdrImage::from_fn(m.width(), m.height(), |x, y| {
                [if relume_probe::luminance(m.get(x, y)) > c.mask_above { 1.0 } else { 0.0 }; 3]
            });
            let m = downsample(&binary, c.downsample);
            if (m.width(), m.height()) != (actual.width(), actual.height()) {
                bail!("{}: the mask is {}x{}, not the images' size", c.name, m.width(), m.height());
            }
            // After a box filter, only pixels wholly inside the mask count.
            m.pixels().iter().map(|p| p[0] >= 0.999).collect()
        }
        None => vec![true; actual.pixels().len()],
    };
    let counted: Vec<usize> = (0..mask.len()).filter(|&i| mask[i]).collect();
    if counted.is_empty() {
        bail!("{}: the mask leaves no pixel to compare", c.name);
    }
    let mut floor = [0.0f64; 3];
    for &i in &counted {
        for ch in 0..3 {
            floor[ch] += reference.pixels()[i][ch] as f64;
        }
    }
    floor = floor.map(|s| (0.01 * s / counted.len() as f64).max(1e-9));
    let mut errors = Vec::with_capacity(3 * counted.len());
    let mut diff = HdrImage::filled(actual.width(), actual.height(), [0.0; 3]);
    for &i in &counted {
        let (a, r) = (actual.pixels()[i], reference.pixels()[i]);
        let mut e = [0.0f32; 3];
        for ch in 0..3 {
            let rel = (a[ch] as f64 - r[ch] as f64).abs() / (r[ch] as f64).max(floor[ch]);
            errors.push(if rel.is_finite() { rel } else { f64::INFINITY });
            e[ch] = rel as f32;
        }
        diff.pixels_mut()[i] = e;
    }
    errors.sort_by(f64::total_cmp);
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let k = ((errors.len() - 1) as f64 * c.tolerance.percentile / 100.0).round() as usize;
    let t = c.tolerance;
    for (metric, value, tolerance) in [
        ("mean relative".to_string(), mean, t.mean_rel),
        (format!("p{} relative", t.percentile), errors[k], t.percentile_rel),
        ("max relative".to_string(), errors[errors.len() - 1], t.max_rel),
    ] {
        rows.push(Row { scene: scene.into(), compare: c.name.clone(), metric, value, tolerance });
    }
    let slug: String = c.name.chars().map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '_' }).collect();
    let shown = WriteOptions { exposure: 0.0, ..WriteOptions::default() };
    io::write_image(&places.out.join(format!("{slug}_actual.exr")), &actual, &WriteOptions::default())?;
    io::write_image(&places.out.join(format!("{slug}_actual.png")), &actual, &shown)?;
    io::write_image(&places.out.join(format!("{slug}_reference.png")), &reference, &shown)?;
    // The difference as relative error, 10% white.
    let scaled =
        HdrImage::from_fn(diff.width(), diff.height(), |x, y| diff.get(x, y).map(|v| (v * 10.0).min(1.0)));
    io::write_image(
        &places.out.join(format!("{slug}_diff.png")),
        &scaled,
        &WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..WriteOptions::default() },
    )?;
    Ok(())
}

/// Runs every scene (or blesses their goldens) and writes `target/regress/report.md`.
pub fn run(root: &Path, bless: bool) -> Result<()> {
    let required = std::env::var("RELUME_REQUIRE_DATA").is_ok_and(|v| v == "1");
    let data =
        std::env::var_os("RELUME_DATA").map(PathBuf::from).unwrap_or_else(|| root.join("../shared/data"));
    let target =
        std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root.join("target"));
    // The binary the workspace's tests use: after `cargo test` (as in CI) this builds nothing,
    // where `cargo build -p relume-cli` would rebuild with other features unified.
    crate::cargo(&["test", "--workspace", "--no-run", "-q"], &[])?;
    let relume = target.join("debug").join(if cfg!(windows) { "relume.exe" } else { "relume" });
    let out_root = target.join("regress");
    let _ = std::fs::remove_dir_all(&out_root);
    std::fs::create_dir_all(&out_root)?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("tests/scenes"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    let mut failures = Vec::new();
    let mut descriptions = Vec::new();
    let bar = indicatif::ProgressBar::new(files.len() as u64);
    for file in &files {
        let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        bar.set_message(name.clone());
        let text = std::fs::read_to_string(file)?;
        let scene: Scene =
            toml::from_str(&text).with_context(|| format!("{}: not a valid scene", file.display()))?;
        let places =
            Places { data: data.clone(), out: out_root.join(&name), golden: root.join("tests/golden") };
        std::fs::create_dir_all(&places.out)?;
        if let Some(missing) = scene.needs.iter().map(|n| data.join(n)).find(|p| !p.exists()) {
            if required {
                failures.push(format!("{name}: RELUME_REQUIRE_DATA=1 but {} is missing", missing.display()));
            } else {
                bar.println(format!("SKIPPED {name}: {} is not here", missing.display()));
            }
            descriptions.push((name.clone(), scene.description));
            skipped.push(name);
            bar.inc(1);
            continue;
        }
        let result = (|| -> Result<()> {
            for g in &scene.generate {
                generate(g, &places)?;
            }
            if bless {
                for step in &scene.bless {
                    run_step(step, &places, &relume, root)?;
                }
            }
            for step in &scene.run {
                run_step(step, &places, &relume, root)?;
            }
            for c in &scene.compare {
                compare(c, &places, &name, &mut rows)?;
            }
            Ok(())
        })();
        if let Err(e) = result {
            failures.push(format!("{name}: {e:#}"));
        }
        descriptions.push((name, scene.description));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let mut report = String::from(
        "# relume regression report\n\n| scene | comparison | metric | value | tolerance | result |\n|---|---|---|---|---|---|\n",
    );
    for r in &rows {
        let _ = writeln!(
            report,
            "| {} | {} | {} | {:.5} | {} | {} |",
            r.scene,
            r.compare,
            r.metric,
            r.value,
            r.tolerance,
            if r.pass() { "pass" } else { "FAIL" }
        );
    }
    for s in &skipped {
        let _ = writeln!(report, "| {s} | — | — | — | — | SKIPPED |");
    }
    for f in &failures {
        let _ = writeln!(report, "\nERROR {f}");
    }
    report.push_str("\n## Scenes\n\n");
    for (name, description) in &descriptions {
        let _ = writeln!(report, "- `{name}`: {description}");
    }
    std::fs::write(out_root.join("report.md"), &report)?;
    print!("{report}");
    let failed: Vec<&Row> = rows.iter().filter(|r| !r.pass()).collect();
    eprintln!(
        "xtask: regress: {} scenes, {} metrics, {} failed, {} skipped, {} errors; see {}",
        files.len(),
        rows.len(),
        failed.len(),
        skipped.len(),
        failures.len(),
        out_root.join("report.md").display()
    );
    if !failed.is_empty() || !failures.is_empty() {
        bail!("regression comparisons failed");
    }
    Ok(())
}
