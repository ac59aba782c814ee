//! `cargo xtask targets`: the whole-process speed targets of issue 17, measured on this machine
//! in interleaved rounds, each with its bound and whether the median meets it; into
//! `target/targets/report.md`. Needs `../shared/data` and a release build of the CLI, which it
//! makes. It measures and reports; it fails only when a run fails, since a shared machine's
//! minute-to-minute speed is not the code's.
//!
//! Interleaving matters more than the number of rounds: the two sides of each ratio run back to
//! back, so a slow stretch of the machine slows both.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use relume_probe::HdrImage;
use relume_probe::io::{WriteOptions, write_image};

/// Rounds of `probe info` and `prefilter` per probe.
const AUTO_ROUNDS: usize = 5;
/// Rounds of delight at one and at two threads.
const THREAD_ROUNDS: usize = 6;
/// Runs of delight at 4096².
const BIG_RUNS: usize = 3;
/// Runs of `prefilter --method sh` per probe size, for the reference's share.
const SHARE_RUNS: usize = 5;
/// Issue 17's least gain from a second thread, delight of Spot at 2048².
const SECOND_THREAD: f64 = 1.7;

/// One target: what it is, what was measured, the bound and the verdict.
struct Row {
    what: String,
    measured: String,
    bound: String,
    verdict: Verdict,
}

/// Whether a row's bound was met, and when it was not, whether the machine could have met it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Verdict {
    Met,
    Missed,
    /// Missed in rounds where the machine itself was short of the bound: its ceiling, the most
    /// any program got from it then, was under the bound, so the run could not show the target.
    OutOfReach,
}

impl Verdict {
    fn of(met: bool) -> Verdict {
        if met { Verdict::Met } else { Verdict::Missed }
    }
}

pub fn run(root: &Path) -> Result<()> {
    let data = root.join("../shared/data");
    if !data.join("probes").is_dir() {
        bail!("{} is not here: the targets are measured on the shared probes and Spot", data.display());
    }
    crate::cargo(&["build", "--release", "-q", "-p", "relume-cli"], &[])?;
    let bin = root.join("target/release/relume");
    let work = root.join("target/targets");
    std::fs::create_dir_all(&work)?;
    let mut rows = auto_cost(&bin, &data, &work)?;
    rows.extend(reference_share(&bin, &data, &work)?);
    rows.push(second_thread(&bin, &data, &work)?);
    rows.extend(delight_4096(&bin, &data, &work)?);
    let report = markdown(&rows);
    std::fs::write(work.join("report.md"), &report)?;
    eprint!("{report}");
    eprintln!("xtask targets: wrote {}", work.join("report.md").display());
    Ok(())
}

/// Every probe file in the shared data, with the flag its mapping needs.
fn shared_probes(data: &Path) -> Result<Vec<(PathBuf, Vec<&'static str>)>> {
    let mut out = Vec::new();
    for folder in std::fs::read_dir(data.join("probes"))? {
        let folder = folder?.path();
        if !folder.is_dir() {
            continue;
        }
        for file in std::fs::read_dir(&folder)? {
            let path = file?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
            let is_probe = name.ends_with(".exr") || name.ends_with(".hdr");
            // The mirror ball's coverage map sits beside it; it is a mask, not a probe.
            if is_probe && !name.contains("_coverage") {
                let ball = folder.ends_with("mirrorball");
                out.push((path, if ball { vec!["--mapping", "mirrorball"] } else { vec![] }));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Issue 17: "`relume prefilter P -o irr.exr` (auto, tolerance 1%) takes ≤ 1.5× the time of
/// `relume probe info P --json`, plus 20 ms, as a whole process", on every shared probe.
fn auto_cost(bin: &Path, data: &Path, work: &Path) -> Result<Vec<Row>> {
    let out = work.join("irr.exr");
    let mut rows = Vec::new();
    for (probe, flags) in shared_probes(data)? {
        let (mut info, mut auto) = (Vec::new(), Vec::new());
        for _ in 0..AUTO_ROUNDS {
            info.push(wall(
                Command::new(bin).args(["probe", "info"]).arg(&probe).args(&flags).arg("--json"),
            )?);
            let _ = std::fs::remove_file(&out);
            auto.push(wall(Command::new(bin).arg("prefilter").arg(&probe).args(&flags).arg("-o").arg(&out))?);
        }
        let (info, auto) = (median(&mut info) * 1e3, median(&mut auto) * 1e3);
        let bound = 1.5 * info + 20.0;
        let name = probe.strip_prefix(data.join("probes")).unwrap_or(&probe).display().to_string();
        rows.push(Row {
            what: format!("auto prefilter, {name}"),
            measured: format!("{auto:.1} ms (info {info:.1} ms)"),
            bound: format!("≤ {bound:.1} ms"),
            verdict: Verdict::of(auto <= bound),
        });
    }
    let _ = std::fs::remove_file(&out);
    Ok(rows)
}

/// Issue 17: "The reference costs ≤ 20% of the prefilter stage for `--method sh`", at 1k
/// (venice_sunset as stored) and at 4k (the same probe resampled to 4096 × 2048). What the
/// reference costs is what the stage loses to it: the stage with the estimate less the stage
/// with `--estimate off`, run back to back. Its read of the probe into cells is shared with the
/// ringing check, which reads the probe itself when there is no reference.
fn reference_share(bin: &Path, data: &Path, work: &Path) -> Result<Vec<Row>> {
    let venice = data.join("probes/polyhaven_1k/venice_sunset_1k.hdr");
    let big = work.join("venice_4k.exr");
    let mut convert = Command::new(bin);
    convert
        .args(["probe", "convert"])
        .arg(&venice)
        .args(["--to", "latlong", "--size", "4096", "-o"])
        .arg(&big);
    let _ = std::fs::remove_file(&big);
    wall(&mut convert)?;
    let mut rows = Vec::new();
    for (name, probe) in [("1k", &venice), ("4k", &big)] {
        let (mut shares, mut with, mut without) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..SHARE_RUNS {
            let (on, off) = (sh_stage(bin, probe, work, "on")?, sh_stage(bin, probe, work, "off")?);
            shares.push((on - off) / on);
            with.push(on);
            without.push(off);
        }
        let (share, on, off) = (median(&mut shares), median(&mut with), median(&mut without));
        rows.push(Row {
            what: format!("prefilter --method sh, {name}: the reference's share of the stage"),
            measured: format!(
                "{:.0}% (median of {SHARE_RUNS}; the stage {on:.1} ms, {off:.1} ms with --estimate off)",
                share * 100.0
            ),
            bound: "≤ 20%".into(),
            verdict: Verdict::of(share <= 0.2),
        });
    }
    let _ = std::fs::remove_file(&big);
    Ok(rows)
}

/// The prefilter stage's milliseconds in one `prefilter --method sh --order 2` of `probe` with
/// `--estimate` `estimate`, from the run's report.
fn sh_stage(bin: &Path, probe: &Path, work: &Path, estimate: &str) -> Result<f64> {
    let (out, report) = (work.join("irr.exr"), work.join("sh.json"));
    let _ = std::fs::remove_file(&out);
    let mut run = Command::new(bin);
    run.arg("prefilter").arg(probe).args(["--method", "sh", "--order", "2", "--estimate", estimate, "-o"]);
    wall(run.arg(&out).arg("--report").arg(&report))?;
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&report)?)?;
    json["timings_ms"]["prefilter"].as_f64().context("a report without the prefilter stage's time")
}

/// Issue 17: "2048² gets ≥ 1.7× from a second thread", delight of Spot whole process. Each
/// round also runs two one-thread delights side by side: what they gain over one alone is the
/// most that any program gets from this machine's second core at that moment, the ceiling
/// against which the ratio is read.
fn second_thread(bin: &Path, data: &Path, work: &Path) -> Result<Row> {
    let radiance = constant_texture(work, 2048)?;
    let (mut one, mut two, mut ratios, mut ceilings) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let threads = |n: &str, out: &str| {
        let mut c = Command::new(bin);
        c.args(delight(data, &radiance, &work.join(out))).env("RAYON_NUM_THREADS", n);
        c
    };
    for _ in 0..THREAD_ROUNDS {
        let a = wall(&mut threads("1", "albedo.exr"))?;
        let b = wall(&mut threads("2", "albedo.exr"))?;
        let pair = side_by_side(&mut threads("1", "albedo.exr"), &mut threads("1", "albedo_2.exr"))?;
        one.push(a);
        two.push(b);
        ratios.push(a / b);
        ceilings.push(2.0 * a / pair);
    }
    let _ = std::fs::remove_file(&radiance);
    let _ = std::fs::remove_file(work.join("albedo_2.exr"));
    let (one, two, ratio) = (median(&mut one), median(&mut two), median(&mut ratios));
    let ceiling = median(&mut ceilings);
    // `median` sorted the ratios and the ceilings.
    let spread = |v: &[f64]| format!("{:.2}–{:.2}", v[0], v[v.len() - 1]);
    Ok(Row {
        what: "delight Spot 2048², second thread".into(),
        measured: format!(
            "{ratio:.2}× (median of {THREAD_ROUNDS} rounds, {}; medians {:.0} / {:.0} ms); the machine's ceiling {ceiling:.2}× ({}: two one-thread runs side by side against one alone)",
            spread(&ratios),
            one * 1e3,
            two * 1e3,
            spread(&ceilings),
        ),
        bound: format!("≥ {SECOND_THREAD:.2}×"),
        verdict: second_thread_verdict(ratio, ceiling),
    })
}

/// The second thread's verdict: a gain under the bound is out of reach when the machine's
/// ceiling in the same rounds was under it too.
fn second_thread_verdict(ratio: f64, ceiling: f64) -> Verdict {
    match (ratio >= SECOND_THREAD, ceiling >= SECOND_THREAD) {
        (true, _) => Verdict::Met,
        (false, true) => Verdict::Missed,
        (false, false) => Verdict::OutOfReach,
    }
}

/// Issue 17: "Spot at 4096² in ≤ 2.5 s and ≤ 30 B per texel".
fn delight_4096(bin: &Path, data: &Path, work: &Path) -> Result<Vec<Row>> {
    let n = 4096;
    let radiance = constant_texture(work, n)?;
    let (mut seconds, mut peak_kib) = (Vec::new(), 0u64);
    for _ in 0..BIG_RUNS {
        let mut timed = Command::new("/usr/bin/time");
        timed.args(["-f", "%M"]).arg(bin).args(delight(data, &radiance, &work.join("albedo.exr")));
        let start = Instant::now();
        let o = timed.output().context("running /usr/bin/time")?;
        seconds.push(start.elapsed().as_secs_f64());
        let err = String::from_utf8_lossy(&o.stderr);
        if !o.status.success() {
            bail!("delight at {n}² failed: {err}");
        }
        let kib: u64 = err.lines().last().unwrap_or("").trim().parse().context("/usr/bin/time's %M")?;
        peak_kib = peak_kib.max(kib);
    }
    let _ = std::fs::remove_file(&radiance);
    let s = median(&mut seconds);
    let per_texel = peak_kib as f64 * 1024.0 / (n * n) as f64;
    Ok(vec![
        Row {
            what: format!("delight Spot {n}², time"),
            measured: format!("{s:.2} s (median of {BIG_RUNS})"),
            bound: "≤ 2.5 s".into(),
            verdict: Verdict::of(s <= 2.5),
        },
        Row {
            what: format!("delight Spot {n}², peak memory"),
            measured: format!(
                "{per_texel:.1} B per texel ({:.0} MiB, the largest of {BIG_RUNS})",
                peak_kib as f64 / 1024.0
            ),
            bound: "≤ 30 B per texel".into(),
            verdict: Verdict::of(per_texel <= 30.0),
        },
    ])
}

/// The arguments of `relume delight` of Spot under pmndrs apartment, without visibility, the
/// texture given, into `out`; any albedo left there from the last run is removed first.
fn delight(data: &Path, radiance: &Path, out: &Path) -> Vec<OsString> {
    let _ = std::fs::remove_file(out);
    let mut args: Vec<OsString> = vec!["delight".into(), "--mesh".into()];
    args.push(data.join("meshes/spot/spot_triangulated.obj").into());
    args.extend(["--radiance".into(), radiance.into(), "--probe".into()]);
    args.push(data.join("probes/pmndrs_512/apartment.exr").into());
    args.extend(["--visibility", "off", "--max-memory", "20G", "-o"].map(OsString::from));
    args.push(out.into());
    args
}

/// A PFM of one colour: delighting costs the same whatever the texture shows (as in
/// `cargo xtask delight-chart`).
fn constant_texture(work: &Path, n: usize) -> Result<PathBuf> {
    let path = work.join(format!("radiance_{n}.pfm"));
    write_image(&path, &HdrImage::filled(n, n, [0.4, 0.35, 0.3]), &WriteOptions::default())?;
    Ok(path)
}

/// The wall seconds of `command`, which must succeed; its output is dropped.
fn wall(command: &mut Command) -> Result<f64> {
    let start = Instant::now();
    let o = command.output().with_context(|| format!("running {:?}", command.get_program()))?;
    let seconds = start.elapsed().as_secs_f64();
    if !o.status.success() {
        bail!("{command:?} failed: {}", String::from_utf8_lossy(&o.stderr));
    }
    Ok(seconds)
}

/// The wall seconds until both `first` and `second`, started together, have finished; both
/// must succeed.
fn side_by_side(first: &mut Command, second: &mut Command) -> Result<f64> {
    let start = Instant::now();
    let spawn = |c: &mut Command| c.stdout(Stdio::null()).stderr(Stdio::piped()).spawn();
    let (a, b) = (spawn(first)?, spawn(second)?);
    let outputs = [a.wait_with_output()?, b.wait_with_output()?];
    let seconds = start.elapsed().as_secs_f64();
    if let Some(o) = outputs.iter().find(|o| !o.status.success()) {
        bail!("a run side by side failed: {}", String::from_utf8_lossy(&o.stderr));
    }
    Ok(seconds)
}

/// The median of `values`, which it sorts.
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) }
}

fn markdown(rows: &[Row]) -> String {
    let count = |v: Verdict| rows.iter().filter(|r| r.verdict == v).count();
    let out_of_reach = match count(Verdict::OutOfReach) {
        0 => String::new(),
        n => format!(" {n} missed with the machine's ceiling under the bound: out of its reach."),
    };
    let mut s = format!(
        "# Speed targets (issue 17), whole processes on this machine\n\n{} of {} met.{out_of_reach}\n\n| target | measured | bound | |\n|---|---|---|---|\n",
        count(Verdict::Met),
        rows.len()
    );
    for r in rows {
        let verdict = match r.verdict {
            Verdict::Met => "met",
            Verdict::Missed => "**missed**",
            Verdict::OutOfReach => "**missed**, the machine's ceiling under the bound",
        };
        s += &format!("| {} | {} | {} | {verdict} |\n", r.what, r.measured, r.bound);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two run at once, and either failing fails the pair. Sleeps, not work, so that a
    /// busy machine cannot stretch them: one after the other would take 0.6 s.
    #[test]
    fn side_by_side_runs_both_at_once_and_needs_both_to_succeed() {
        let sleep = || {
            let mut c = Command::new("sleep");
            c.arg("0.3");
            c
        };
        let seconds = side_by_side(&mut sleep(), &mut sleep()).unwrap();
        assert!((0.3..0.5).contains(&seconds), "{seconds} s for two 0.3 s sleeps");
        assert!(side_by_side(&mut Command::new("true"), &mut Command::new("false")).is_err());
        assert!(side_by_side(&mut Command::new("false"), &mut Command::new("true")).is_err());
    }

    /// A gain under the bound is the program's miss only where the machine could give more.
    #[test]
    fn second_thread_out_of_reach_only_when_the_ceiling_is_under_the_bound_too() {
        let check = |ratio, ceiling, expect| assert_eq!(second_thread_verdict(ratio, ceiling), expect);
        check(1.70, 1.95, Verdict::Met);
        check(1.75, 1.50, Verdict::Met);
        check(1.69, 1.70, Verdict::Missed);
        check(1.56, 1.51, Verdict::OutOfReach);
    }

    #[test]
    fn the_summary_counts_each_verdict() {
        let row = |verdict| Row { what: "w".into(), measured: "m".into(), bound: "b".into(), verdict };
        let rows = [row(Verdict::Met), row(Verdict::Missed), row(Verdict::OutOfReach), row(Verdict::Met)];
        let s = markdown(&rows);
        assert!(s.contains("2 of 4 met. 1 missed with the machine's ceiling under the bound"), "{s}");
        assert_eq!(s.matches("| met |").count(), 2, "{s}");
        assert_eq!(s.matches("**missed**").count(), 2, "{s}");
        assert!(!markdown(&rows[..2]).contains("reach"));
    }

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
    }
}
