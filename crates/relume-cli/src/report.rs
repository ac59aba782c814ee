//! Typed reports. Every command's `--report` is one of the structs here or in its command's
//! module, built from the same parts — the method and its error estimate, the timings, the
//! warnings — and written like every other output.

use std::collections::BTreeMap;
use std::path::Path;

use relume_prefilter::Method;
use relume_prefilter::metrics::ErrorStats;
use serde::Serialize;

use crate::lighting::Selection;

/// Whether `path` is a PNG preview (by its extension).
pub fn is_png(path: &Path) -> bool {
    relume_probe::io::Format::from_extension(path) == Some(relume_probe::io::Format::Png)
}

/// Writes `text` and a line end to stdout, returning the error `println!` would panic on. A
/// reader that stops early (`| head`) closes the pipe: [`is_broken_pipe`] tells `main` to end
/// quietly then.
pub fn print(text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.write_all(b"\n")?;
    out.flush()
}

/// Whether `error` is stdout's reader having gone: not the run's failure, as for `cat` or `rg`.
pub fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|e| {
        e.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

/// `n` and `noun`, plural unless `n` is 1: "1 triangle", "2 triangles".
pub fn counted(n: usize, noun: &str) -> String {
    if n == 1 { format!("1 {noun}") } else { format!("{n} {noun}s") }
}

/// Flags named as a sentence's subject, with its verb: ("--a is", "--a, --b and --c are");
/// `None` for none.
pub fn flags_are(flags: &[impl AsRef<str>]) -> Option<String> {
    let verb = if flags.len() == 1 { "is" } else { "are" };
    (!flags.is_empty()).then(|| format!("{} {verb}", and_list(flags)))
}

/// Items in words: "a", "a and b", "a, b and c".
pub fn and_list(items: &[impl AsRef<str>]) -> String {
    let Some((last, rest)) = items.split_last() else { return String::new() };
    let last = last.as_ref();
    match rest {
        [] => last.to_string(),
        _ => {
            let rest: Vec<&str> = rest.iter().map(AsRef::as_ref).collect();
            format!("{} and {last}", rest.join(", "))
        }
    }
}

/// Prints warnings on stderr, one line each.
pub fn show_warnings(warnings: &[String]) {
    for w in warnings {
        say!("relume: warning: {w}");
    }
}

/// Which normals an error estimate was measured on.
#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Normals {
    /// An even Fibonacci lattice over the sphere: a bare prefilter, which has no mesh.
    Fibonacci,
    /// Normals of the mesh's own texels.
    Mesh,
}

/// A method's estimated error against the reference, in the shape every report uses: the
/// statistics of `relume_prefilter::metrics` by their names, and which normals they were
/// measured on.
#[derive(Clone, Debug)]
pub struct ErrorEstimate {
    /// The statistics.
    pub stats: ErrorStats,
    /// Which normals.
    pub normals: Normals,
}

impl ErrorEstimate {
    /// The estimate from measured statistics on `normals`.
    pub fn new(stats: &ErrorStats, normals: Normals) -> ErrorEstimate {
        ErrorEstimate { stats: *stats, normals }
    }
}

impl Serialize for ErrorEstimate {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let e = &self.stats;
        let mut out = serializer.serialize_struct("ErrorEstimate", 7)?;
        out.serialize_field("rel_rms", &e.rel_rms)?;
        out.serialize_field("rel_max", &e.rel_max)?;
        out.serialize_field("norm_rms", &e.norm_rms)?;
        out.serialize_field("norm_max", &e.norm_max)?;
        out.serialize_field("counted", &e.counted)?;
        out.serialize_field("excluded", &e.excluded)?;
        out.serialize_field("normals", &self.normals)?;
        out.end()
    }
}

/// A method's parameters by name.
pub fn params(method: &Method) -> BTreeMap<&'static str, String> {
    method.params().into_iter().collect()
}

/// What the error estimates were measured against.
#[derive(Clone, Debug, Serialize)]
pub struct Reference {
    /// Always `hybrid`: exact compact sources and an exact remainder.
    pub method: &'static str,
    /// The remainder's exact level, such as `exact2`.
    pub remainder: String,
    /// How the compact sources are integrated.
    pub sources: &'static str,
    /// Time to build and evaluate it from the probe's cells.
    pub ms: f64,
    /// Time to read the probe into those cells, which other work shares: the ringing check
    /// for a named method, every trial for auto.
    pub read_ms: f64,
}

impl Reference {
    /// The reference at exact `level`, which took `seconds` beyond `read_seconds` for reading
    /// the probe into cells.
    pub fn new(level: u32, seconds: f64, read_seconds: f64) -> Reference {
        Reference {
            method: "hybrid",
            remainder: format!("exact{level}"),
            sources: "exact, up to 4x4 sub-pixels",
            ms: seconds * 1e3,
            read_ms: read_seconds * 1e3,
        }
    }
}

/// One candidate `auto` tried.
#[derive(Clone, Debug, Serialize)]
pub struct Trial {
    /// Its family.
    pub method: &'static str,
    /// Its parameters.
    pub params: BTreeMap<&'static str, String>,
    /// Its error.
    pub estimated_error: ErrorEstimate,
    /// Time to build it.
    pub build_ms: f64,
    /// Time per normal.
    pub eval_us_per_normal: f64,
}

/// A compact source a method integrates exactly.
#[derive(Clone, Debug, Serialize)]
pub struct Source {
    /// Its mean direction.
    pub direction: [f32; 3],
    /// Its solid angle.
    pub solid_angle: f64,
    /// Its power over the local background, per channel.
    pub power: [f64; 3],
    /// Its pixels.
    pub pixels: usize,
}

/// How irradiance was computed, and how far it is from the truth: in every lighting report.
#[derive(Clone, Debug, Serialize)]
pub struct MethodReport {
    /// The family: exact, sh, mc, hybrid or table.
    pub method: &'static str,
    /// Its parameters.
    pub params: BTreeMap<&'static str, String>,
    /// One line, such as `sh order=2 window=none`.
    pub label: String,
    /// The tolerance asked for.
    pub tolerance: f64,
    /// The estimated error; `null` with `--estimate off`.
    pub estimated_error: Option<ErrorEstimate>,
    /// What the estimate was measured against; `null` with `--estimate off`.
    pub reference: Option<Reference>,
    /// With auto: every candidate in the order tried.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tried: Option<Vec<Trial>>,
    /// The compact sources the method integrates exactly, if it extracts any.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sources: Vec<Source>,
    /// Evaluations whose E came out negative and were clamped to 0: a ringing series, or a
    /// probe whose negative pixels outweigh the light for some normal. Taken when the report is
    /// built, after the work.
    pub clamped_evaluations: u64,
}

/// "estimated max relative error 0.0082", or "no error estimate" with `--estimate off`.
pub fn error_phrase(selection: &Selection) -> String {
    match &selection.error {
        Some(e) => format!("estimated max relative error {:.4}", e.stats.rel_max),
        None => "no error estimate".into(),
    }
}

impl MethodReport {
    /// The report of `selection`, chosen within `tolerance`.
    pub fn new(selection: &Selection, tolerance: f64) -> MethodReport {
        let sources = selection
            .irradiance
            .sources()
            .iter()
            .map(|s| Source {
                direction: s.direction.vec().to_array(),
                solid_angle: s.solid_angle,
                power: s.power,
                pixels: s.pixels,
            })
            .collect();
        MethodReport {
            method: selection.method.name(),
            params: params(&selection.method),
            label: selection.method.label(),
            tolerance,
            estimated_error: selection.error.clone(),
            reference: selection.reference.clone(),
            tried: selection.tried.clone(),
            sources,
            clamped_evaluations: selection.irradiance.clamp_count(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_count_of_one_is_singular() {
        let said: Vec<String> = [0, 1, 2].iter().map(|&n| counted(n, "triangle")).collect();
        assert_eq!(said, ["0 triangles", "1 triangle", "2 triangles"]);
    }
}
