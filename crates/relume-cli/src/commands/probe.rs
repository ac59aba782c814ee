//! `relume probe info` and `relume probe convert`.

use anyhow::Result;
use relume_probe::io::{self, WriteOptions};
use relume_probe::{LatLongConvention, Mapping};
use serde::Serialize;

use crate::args::{ConvertArgs, InfoArgs};
use std::path::Path;

use crate::inputs::{self, BadPixelPolicy, LoadedProbe};
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::preview;
use crate::report::{print, show_warnings};

/// The primaries a file declares.
#[derive(Serialize)]
struct Primaries {
    red: [f64; 2],
    green: [f64; 2],
    blue: [f64; 2],
    white: [f64; 2],
    rec709: bool,
}

/// `relume probe info --json`.
#[derive(Serialize)]
struct InfoReport {
    file: String,
    format: &'static str,
    mapping: &'static str,
    /// The convention the map was read in: `--convention`, its file's record, or openexr.
    convention: &'static str,
    width: usize,
    height: usize,
    channels: usize,
    valid_pixels: usize,
    min: [f64; 3],
    max: [f64; 3],
    mean: [f64; 3],
    power: [f64; 3],
    brightest_direction: [f32; 3],
    nan: usize,
    inf: usize,
    negative: usize,
    most_negative: f64,
    negative_share: [f64; 3],
    chromaticities: Option<Primaries>,
    warnings: Vec<String>,
}

fn info_report(file: &Path, input: &LoadedProbe, warnings: Vec<String>) -> InfoReport {
    let probe = &input.probe;
    let stats = probe.stats();
    InfoReport {
        file: file.display().to_string(),
        format: input.format.name(),
        mapping: probe.mapping().name(),
        convention: input.convention.name(),
        width: probe.image().width(),
        height: probe.image().height(),
        channels: 3,
        valid_pixels: stats.valid_pixels,
        min: stats.min,
        max: stats.max,
        mean: stats.mean,
        power: stats.power,
        brightest_direction: stats.brightest_direction.vec().to_array(),
        // Counted over the whole file, as read: a cross's empty tiles and a ball's corners too.
        nan: input.bad.nan,
        inf: input.bad.inf,
        negative: input.bad.negative,
        most_negative: input.pixels.most_negative,
        negative_share: input.pixels.negative_share,
        chromaticities: input.chromaticities.map(|c| Primaries {
            red: c.red,
            green: c.green,
            blue: c.blue,
            white: c.white,
            rec709: c.is_rec709(),
        }),
        warnings,
    }
}

/// One file's entry in the JSON of several: its report, or why it could not be read.
#[derive(Serialize)]
#[serde(untagged)]
enum InfoEntry {
    Read(Box<InfoReport>),
    Failed { file: String, error: String },
}

/// `relume probe info`: each file in turn. With several, one that cannot be read is said and
/// the rest are still read, as `file *` would; the run then fails, naming how many.
pub fn info(args: &InfoArgs) -> Result<()> {
    if let [file] = args.files.as_slice() {
        let r = read_info(args, file)?;
        return Ok(print(&if args.json { serde_json::to_string_pretty(&r)? } else { info_text(&r) })?);
    }
    let (mut entries, mut failed) = (Vec::new(), 0);
    for (k, file) in args.files.iter().enumerate() {
        match read_info(args, file) {
            Ok(r) if args.json => entries.push(InfoEntry::Read(Box::new(r))),
            Ok(r) => print(&format!("{}{}", if k == 0 { "" } else { "\n" }, info_text(&r)))?,
            Err(e) => {
                say!("relume: error: {e:#}");
                failed += 1;
                entries.push(InfoEntry::Failed { file: file.display().to_string(), error: format!("{e:#}") });
            }
        }
    }
    if args.json {
        print(&serde_json::to_string_pretty(&entries)?)?;
    }
    if failed > 0 {
        anyhow::bail!("{failed} of {} files could not be read", args.files.len());
    }
    Ok(())
}

/// One file's report; its warnings go to stderr as it is read. Bad pixels are counted, not
/// refused: counting them is part of the report.
fn read_info(args: &InfoArgs, file: &Path) -> Result<InfoReport> {
    let input = inputs::probe(file, &args.input, &args.images, BadPixelPolicy::Keep)?;
    let warnings = inputs::probe_warnings(&input);
    show_warnings(&warnings);
    Ok(info_report(file, &input, warnings))
}

/// `probe info`'s lines for a reader.
fn info_text(r: &InfoReport) -> String {
    let f = |v: [f64; 3]| format!("{:.6e} {:.6e} {:.6e}", v[0], v[1], v[2]);
    let d = r.brightest_direction;
    let mut lines = vec![
        format!("file:        {}", r.file),
        format!("format:      {}", r.format),
        match r.convention {
            // OpenEXR's is the default, said only where another is read.
            "openexr" => format!("mapping:     {}", r.mapping),
            other => format!("mapping:     {} ({other} convention)", r.mapping),
        },
        format!("size:        {}x{}, 3 channels, {} valid pixels", r.width, r.height, r.valid_pixels),
        format!("min:         {}", f(r.min)),
        format!("max:         {}", f(r.max)),
        format!("mean:        {}", f(r.mean)),
        format!("power:       {}  (∫L dΩ, W/m² per channel unit)", f(r.power)),
        format!("brightest:   ({:.4}, {:.4}, {:.4})", d[0], d[1], d[2]),
        format!("bad pixels:  {} NaN, {} Inf, {} negative", r.nan, r.inf, r.negative),
    ];
    if r.negative > 0 {
        let s = r.negative_share.map(|v| 100.0 * v);
        lines.push(format!(
            "negatives:   the most negative {:.4e}; {:.4}% {:.4}% {:.4}% of the power (R G B)",
            r.most_negative, s[0], s[1], s[2]
        ));
    }
    if let Some(c) = &r.chromaticities {
        let which = if c.rec709 { " (Rec.709)" } else { " (not Rec.709)" };
        lines.push(format!(
            "primaries:   red {:?} green {:?} blue {:?} white {:?}{which}",
            c.red, c.green, c.blue, c.white
        ));
    }
    lines.join("\n")
}

/// What converting needs at its peak: the decoded input and the resampled output.
fn convert_estimate(
    args: &ConvertArgs,
    files: &[std::path::PathBuf],
    to: Mapping,
) -> Result<memory::Estimate> {
    let (out, size) = match args.size {
        Some(s) => {
            let (w, h) = s.for_mapping(to).map_err(|e| anyhow::anyhow!("--size {s}: {e}"))?;
            ((w * h) as u64, format!("{w}x{h}"))
        }
        None => (files.iter().map(|f| memory::pixels(f)).sum(), "its own size".into()),
    };
    // The resampled image and the encoder's copy of it.
    Ok(memory::Estimate::new(
        files.iter().map(|f| memory::image(f)).sum(),
        2 * memory::IMAGE_PER_PIXEL * out,
        format!("converting {} to {size}", memory::named_size(&args.input_file)),
        "a smaller --size would fit".into(),
    ))
}

/// `relume probe convert`
pub fn convert(args: &ConvertArgs) -> Result<()> {
    let to = Mapping::from(args.to);
    let paths =
        if to == Mapping::CubeFaces { io::cube_face_paths(&args.output)? } else { vec![args.output.clone()] };
    let files = inputs::probe_files(&args.input_file, &args.input)?;
    let planned: Vec<(&Path, Kind)> = paths.iter().map(|p| (p.as_path(), Kind::Image)).collect();
    let outputs = Outputs::plan(&planned, &files)?;
    convert_estimate(args, &files, to)?.check(args.resources.limit())?;
    let input = inputs::probe(&args.input_file, &args.input, &args.images, BadPixelPolicy::Refuse)?;
    let mut warnings = inputs::probe_warnings(&input);
    let convention = LatLongConvention::from(args.to_convention);
    if convention != LatLongConvention::OpenExr
        && io::Format::from_extension(&args.output) != Some(io::Format::Exr)
    {
        // Only an EXR carries the attribute that reads it back as written.
        warnings.push(format!(
            "{}: its format records no convention, so relume reads it back in openexr's unless --convention {} is given (an .exr records it)",
            args.output.display(),
            convention.name()
        ));
    }
    let preview = Some(&args.preview);
    warnings.extend(crate::outputs::unused_output_flags(&[&args.output], preview, args.pixel_type));
    show_warnings(&warnings);
    let (w, h) = match args.size {
        Some(s) => s.for_mapping(to).map_err(|e| anyhow::anyhow!("--size {s}: {e}"))?,
        None => input.probe.natural_size(to),
    };
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!("resampling to {} {w}x{h}", to.name()));
    spinner.enable_steady_tick(std::time::Duration::from_millis(100));
    let world_from_out = convention.rotation();
    let converted = input.probe.resample(to, w, h, world_from_out)?;
    spinner.finish_and_clear();
    let exposure = preview::stops(args.preview.exposure(), converted.image());
    let options = WriteOptions {
        pixel_type: args.pixel_type.unwrap_or_default().into(),
        mapping: Some(to),
        convention,
        exposure,
        tonemap: args.preview.tonemap().into(),
    };
    if to == Mapping::CubeFaces {
        let faces = io::split_cube_faces(converted.image(), &args.output.display().to_string())?;
        for (face, path) in faces.iter().zip(&paths) {
            outputs.write_image(path, face, &WriteOptions { mapping: None, ..options })?;
        }
    } else {
        outputs.write_image(&args.output, converted.image(), &options)?;
    }
    outputs.commit()?;
    let stats = converted.stats();
    if stats.negative > 0 && io::Format::from_extension(&args.output) == Some(io::Format::Hdr) {
        let share = stats.negative_share.iter().fold(0.0f64, |a, &b| a.max(b));
        say!(
            "relume: warning: {}: {} with negative channels written as 0, since .hdr's RGBE holds none \
             ({:.4}% of the power; .exr and .pfm keep them)",
            args.output.display(),
            crate::report::counted(stats.negative, "pixel"),
            100.0 * share
        );
    }
    let (before, after) = (input.probe.stats().power, stats.power);
    let shown = if io::Format::from_extension(&args.output) == Some(io::Format::Png) {
        format!(", preview exposure {exposure:+.2} EV")
    } else {
        String::new()
    };
    say!(
        "relume: wrote {} ({} {w}x{h}); power {:.4e} -> {:.4e} (green, {:+.3}%){shown}",
        args.output.display(),
        to.name(),
        before[1],
        after[1],
        100.0 * (after[1] - before[1]) / before[1].max(1e-30)
    );
    Ok(())
}
