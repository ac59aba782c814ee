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
use relume_testkit::{Check, Metric, RelErrors};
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

/// One bound on a statistic of the relative error |a − r| / max(r, 1% of the reference's mean),
/// per pixel and channel, with where the bound came from.
#[derive(Deserialize, Clone)]
#[serde(deny_unknown_fields)]
struct CheckSpec {
    /// `mean`, `max`, or `percentile` (with `percentile`).
    metric: MetricName,
    /// Which percentile, for `percentile`.
    percentile: Option<f64>,
    /// The statistic must be at most this.
    below: f64,
    /// Where the bound came from.
    why: String,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum MetricName {
    Mean,
    Percentile,
    Max,
}

impl CheckSpec {
    fn check(&self) -> Result<Check> {
        let metric = match (self.metric, self.percentile) {
            (MetricName::Mean, None) => Metric::Mean,
            (MetricName::Max, None) => Metric::Max,
            (MetricName::Percentile, Some(p)) if (0.0..=100.0).contains(&p) => Metric::Percentile(p),
            _ => bail!("a check names `percentile` exactly when its metric is percentile, in [0, 100]"),
        };
        Ok(Check { metric, below: self.below, why: self.why.clone() })
    }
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
    /// The least share of pixels the mask must keep. Required for a mask the program under
    /// test wrote (`{out}`): a mask that keeps nothing would pass every check.
    min_coverage: Option<f64>,
    /// Box-filter both images down by this factor first.
    #[serde(default = "one")]
    downsample: usize,
    /// The bounds; an empty list fails.
    #[serde(default)]
    check: Vec<CheckSpec>,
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
    let (pixels, w, h) =
        relume_testkit::box_downsample(image.pixels(), image.width(), image.height(), factor);
    HdrImage::new(w, h, pixels).expect("box_downsample keeps its size")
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

/// One check's outcome.
struct Row {
    scene: String,
    compare: String,
    metric: String,
    value: f64,
    tolerance: f64,
    why: String,
}

impl Row {
    fn pass(&self) -> bool {
        self.value <= self.tolerance
    }
}

/// The pixels `c`'s mask keeps (all without one), checked against its minimum coverage.
fn mask_of(c: &Compare, places: &Places, size: (usize, usize)) -> Result<Vec<bool>> {
    let Some(m) = &c.mask else { return Ok(vec![true; size.0 * size.1]) };
    let from_program = m.contains("{out}");
    let m = read(Path::new(&places.expand(m)))?;
    let binary = HdrImage::from_fn(m.width(), m.height(), |x, y| {
        [if relume_probe::luminance(m.get(x, y)) > c.mask_above { 1.0 } else { 0.0 }; 3]
    });
    let m = downsample(&binary, c.downsample);
    if (m.width(), m.height()) != size {
        bail!("{}: the mask is {}x{}, not the images' size", c.name, m.width(), m.height());
    }
    // After a box filter, only pixels wholly inside the mask count.
    let keep: Vec<bool> = m.pixels().iter().map(|p| p[0] >= 0.999).collect();
    let share = keep.iter().filter(|k| **k).count() as f64 / keep.len() as f64;
    match c.min_coverage {
        Some(min) if share < min => {
            bail!("{}: the mask keeps {:.1}% of pixels, under its {:.1}%", c.name, 100.0 * share, 100.0 * min)
        }
        None if from_program => bail!("{}: a mask the program wrote needs a min_coverage", c.name),
        _ => Ok(keep),
    }
}

/// Compares two images by `c`'s checks and writes the actual, reference and difference previews.
fn compare(c: &Compare, places: &Places, scene: &str, rows: &mut Vec<Row>) -> Result<()> {
    let actual = downsample(&read(Path::new(&places.expand(&c.actual)))?, c.downsample);
    let reference = downsample(&read(Path::new(&places.expand(&c.reference)))?, c.downsample);
    let size = (reference.width(), reference.height());
    if (actual.width(), actual.height()) != size {
        bail!(
            "{}: the actual image is {}x{} but the reference is {}x{}",
            c.name,
            actual.width(),
            actual.height(),
            size.0,
            size.1
        );
    }
    let mask = mask_of(c, places, size)?;
    let errors = RelErrors::of(actual.pixels(), reference.pixels(), Some(&mask));
    let checks: Vec<Check> = c.check.iter().map(CheckSpec::check).collect::<Result<_>>()?;
    let results = errors.evaluate(&checks).map_err(|e| anyhow::anyhow!("{}: {e}", c.name))?;
    for (check, value, _) in results {
        rows.push(Row {
            scene: scene.into(),
            compare: c.name.clone(),
            metric: check.metric.to_string(),
            value,
            tolerance: check.below,
            why: check.why,
        });
    }
    write_previews(c, places, &actual, &reference, &mask)
}

/// The actual and reference images as EXR and PNG, and the relative error as a PNG (10% white).
fn write_previews(
    c: &Compare,
    places: &Places,
    actual: &HdrImage,
    reference: &HdrImage,
    mask: &[bool],
) -> Result<()> {
    let slug: String = c.name.chars().map(|ch| if ch.is_ascii_alphanumeric() { ch } else { '_' }).collect();
    let shown = WriteOptions { exposure: 0.0, ..WriteOptions::default() };
    io::write_image(&places.out.join(format!("{slug}_actual.exr")), actual, &WriteOptions::default())?;
    io::write_image(&places.out.join(format!("{slug}_actual.png")), actual, &shown)?;
    io::write_image(&places.out.join(format!("{slug}_reference.png")), reference, &shown)?;
    let n = reference.pixels().len().max(1) as f64;
    let mut floor = [0.0f64; 3];
    for p in reference.pixels() {
        for ch in 0..3 {
            floor[ch] += p[ch] as f64 / n;
        }
    }
    let diff = HdrImage::from_fn(actual.width(), actual.height(), |x, y| {
        let i = y * actual.width() + x;
        let (a, r) = (actual.get(x, y), reference.get(x, y));
        [0, 1, 2].map(|ch| {
            let rel = (a[ch] - r[ch]).abs() as f64 / (r[ch] as f64).max(0.01 * floor[ch]).max(1e-9);
            if mask[i] { (rel * 10.0).min(1.0) as f32 } else { 0.0 }
        })
    });
    let clamp = WriteOptions { tonemap: relume_probe::color::Tonemap::Clamp, ..WriteOptions::default() };
    io::write_image(&places.out.join(format!("{slug}_diff.png")), &diff, &clamp)?;
    Ok(())
}

/// The outcome of one scene: its rows, or why it could not run.
fn run_scene(
    scene: &Scene,
    places: &Places,
    name: &str,
    bless: bool,
    tools: (&Path, &Path),
) -> Result<Vec<Row>> {
    let (relume, root) = tools;
    for g in &scene.generate {
        generate(g, places)?;
    }
    if bless {
        for step in &scene.bless {
            run_step(step, places, relume, root)?;
        }
    }
    for step in &scene.run {
        run_step(step, places, relume, root)?;
    }
    let mut rows = Vec::new();
    if scene.compare.is_empty() {
        bail!("the scene compares nothing");
    }
    for c in &scene.compare {
        compare(c, places, name, &mut rows)?;
    }
    Ok(rows)
}

/// What every scene came to.
#[derive(Default)]
struct Outcome {
    rows: Vec<Row>,
    skipped: Vec<String>,
    failures: Vec<String>,
    descriptions: Vec<(String, String)>,
}

/// `target/regress/report.md`: every check's value, bound and source, then the scenes.
fn report_markdown(o: &Outcome) -> String {
    let mut report = String::from(
        "# relume regression report\n\n| scene | comparison | metric | value | bound | result | bound from |\n|---|---|---|---|---|---|---|\n",
    );
    for r in &o.rows {
        let result = if r.pass() { "pass" } else { "FAIL" };
        let _ = writeln!(
            report,
            "| {} | {} | {} | {:.5} | {} | {result} | {} |",
            r.scene, r.compare, r.metric, r.value, r.tolerance, r.why
        );
    }
    for s in &o.skipped {
        let _ = writeln!(report, "| {s} | — | — | — | — | SKIPPED | |");
    }
    for f in &o.failures {
        let _ = writeln!(report, "\nERROR {f}");
    }
    report.push_str("\n## Scenes\n\n");
    for (name, description) in &o.descriptions {
        let _ = writeln!(report, "- `{name}`: {description}");
    }
    report
}

/// Runs every scene (or blesses their goldens) and writes `target/regress/report.md`.
pub fn run(root: &Path, bless: bool) -> Result<()> {
    let required = std::env::var("RELUME_REQUIRE_DATA").is_ok_and(|v| v == "1");
    let data = relume_testkit::shared_root();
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
    let mut outcome = Outcome::default();
    let bar = indicatif::ProgressBar::new(files.len() as u64);
    for file in &files {
        let name = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        bar.set_message(name.clone());
        let scene: Scene = toml::from_str(&std::fs::read_to_string(file)?)
            .with_context(|| format!("{}: not a valid scene", file.display()))?;
        let places =
            Places { data: data.clone(), out: out_root.join(&name), golden: root.join("tests/golden") };
        std::fs::create_dir_all(&places.out)?;
        outcome.descriptions.push((name.clone(), scene.description.clone()));
        bar.inc(1);
        if let Some(missing) = scene.needs.iter().map(|n| data.join(n)).find(|p| !p.exists()) {
            if required {
                outcome
                    .failures
                    .push(format!("{name}: RELUME_REQUIRE_DATA=1 but {} is missing", missing.display()));
            } else {
                bar.println(format!("SKIPPED {name}: {} is not here", missing.display()));
            }
            outcome.skipped.push(name);
            continue;
        }
        match run_scene(&scene, &places, &name, bless, (&relume, root)) {
            Ok(rows) => outcome.rows.extend(rows),
            Err(e) => outcome.failures.push(format!("{name}: {e:#}")),
        }
    }
    bar.finish_and_clear();
    let report = report_markdown(&outcome);
    std::fs::write(out_root.join("report.md"), &report)?;
    print!("{report}");
    let failed = outcome.rows.iter().filter(|r| !r.pass()).count();
    eprintln!(
        "xtask: regress: {} scenes, {} checks, {failed} failed, {} skipped, {} errors; see {}",
        files.len(),
        outcome.rows.len(),
        outcome.skipped.len(),
        outcome.failures.len(),
        out_root.join("report.md").display()
    );
    if failed > 0 || !outcome.failures.is_empty() {
        bail!("regression comparisons failed");
    }
    Ok(())
}
