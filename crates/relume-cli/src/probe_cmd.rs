//! `relume probe info` and `relume probe convert`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use relume_probe::io::{self, ChromaticityPolicy, Loaded, ReadOptions, WriteOptions};
use relume_probe::mapping::FACE_NAMES;
use relume_probe::{BadPixels, HdrImage, LatLongConvention, Mapping, Probe, Rotation};
use serde_json::json;

use crate::args::{ChromaticitiesArg, ConvertArgs, InfoArgs, PixelTypeArg, ProbeInput};

/// A probe read from the command line, with what the file said about itself.
pub struct Input {
    pub probe: Probe,
    pub format: io::Format,
    pub chromaticities: Option<relume_probe::color::Chromaticities>,
    pub warnings: Vec<String>,
    /// NaN, Inf and negative pixels as read, before any sanitising.
    pub bad: BadPixels,
    /// How many of them `--sanitize` set to 0.
    pub sanitized: usize,
    pub files: Vec<PathBuf>,
}

/// What to do with pixels that are not radiance.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum BadPixelPolicy {
    /// Fail with their count and first position (the default for commands that use the probe).
    Reject,
    /// Set them to 0 (`--sanitize`).
    Zero,
    /// Leave them for a report to count.
    Keep,
}

fn face_paths(pattern: &Path) -> Result<Vec<PathBuf>> {
    let text = pattern.to_string_lossy();
    if !text.contains("{face}") {
        bail!("{}: cube-faces needs a path containing {{face}}, such as sky_{{face}}.exr", pattern.display());
    }
    Ok(FACE_NAMES.iter().map(|f| PathBuf::from(text.replace("{face}", f))).collect())
}

/// Parses `X,Y,W,H`.
fn parse_crop(text: &str) -> Result<[usize; 4]> {
    let parts: Vec<usize> = text
        .split(',')
        .map(|p| p.trim().parse::<usize>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--ball-crop {text:?}: expected X,Y,W,H as whole numbers"))?;
    match parts.as_slice() {
        [x, y, w, h] => Ok([*x, *y, *w, *h]),
        _ => bail!("--ball-crop {text:?}: expected four numbers X,Y,W,H"),
    }
}

/// Parses `X,Y,Z` as three finite numbers.
pub fn parse_triple(text: &str, flag: &str) -> Result<[f32; 3]> {
    let parts: Vec<f32> = text
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{flag} {text:?}: expected three numbers X,Y,Z"))?;
    match parts.as_slice() {
        [x, y, z] if parts.iter().all(|v| v.is_finite()) => Ok([*x, *y, *z]),
        _ => bail!("{flag} {text:?}: expected three finite numbers X,Y,Z"),
    }
}

/// Reads the probe the arguments name, checks its pixels, and places it in the world.
pub fn load(file: &Path, args: &ProbeInput, policy: BadPixelPolicy) -> Result<Input> {
    let policy = if args.sanitize { BadPixelPolicy::Zero } else { policy };
    let options = ReadOptions {
        max_pixels: args.max_pixels,
        chromaticities: match args.chromaticities {
            ChromaticitiesArg::Keep => ChromaticityPolicy::Keep,
            ChromaticitiesArg::Convert => ChromaticityPolicy::ConvertToRec709,
        },
    };
    let asked = args.mapping.map(Mapping::from);
    let (mut loaded, files) = if asked == Some(Mapping::CubeFaces) {
        let paths = face_paths(file)?;
        let mut faces = Vec::new();
        for p in &paths {
            faces.push(io::read_image(p, &options)?);
        }
        let n = faces[0].image.width();
        for (f, p) in faces.iter().zip(&paths) {
            if f.image.width() != n || f.image.height() != n {
                bail!(
                    "{}: cube faces must all be square and {n}x{n}, this one is {}x{}",
                    p.display(),
                    f.image.width(),
                    f.image.height()
                );
            }
        }
        let mut pixels = Vec::with_capacity(6 * n * n);
        let mut warnings = Vec::new();
        for f in &faces {
            pixels.extend_from_slice(f.image.pixels());
            warnings.extend(f.warnings.iter().cloned());
        }
        let first = faces.swap_remove(0);
        (Loaded { image: HdrImage::new(n, 6 * n, pixels)?, warnings, ..first }, paths)
    } else {
        (io::read_image(file, &options)?, vec![file.to_path_buf()])
    };
    if let Some(text) = &args.ball_crop {
        let [x, y, w, h] = parse_crop(text)?;
        loaded.image =
            loaded.image.crop(x, y, w, h).with_context(|| format!("{}: --ball-crop", file.display()))?;
    }
    let mapping = match asked {
        Some(m) => m,
        None => match loaded.envmap {
            Some(m) => m,
            None => Mapping::detect(loaded.image.width(), loaded.image.height())
                .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?,
        },
    };
    let bad = loaded.image.bad_pixels();
    let sanitized = match policy {
        BadPixelPolicy::Zero => loaded.image.sanitize(),
        BadPixelPolicy::Reject => {
            loaded.image.check_radiance(&file.display().to_string())?;
            0
        }
        BadPixelPolicy::Keep => 0,
    };
    let mut rotation =
        Rotation::yaw_degrees(args.yaw).after(LatLongConvention::from(args.convention).rotation());
    if let Some(text) = &args.probe_rotate {
        let [x, y, z] = parse_triple(text, "--probe-rotate")?;
        rotation = Rotation::euler_xyz_degrees(x, y, z).after(rotation);
    }
    if !(args.probe_scale.is_finite() && args.probe_scale > 0.0) {
        bail!("--probe-scale {}: expected a positive number", args.probe_scale);
    }
    if args.probe_scale != 1.0 {
        loaded.image.scale([args.probe_scale; 3]);
    }
    let Loaded { image, format, chromaticities, warnings, .. } = loaded;
    let probe = Probe::new(image, mapping, rotation)
        .with_context(|| format!("{}: wrong size for the mapping", file.display()))?;
    Ok(Input { probe, format, chromaticities, warnings, bad, sanitized, files })
}

pub fn report_warnings(input: &Input) {
    for w in &input.warnings {
        eprintln!("relume: warning: {}: {w}", input.files[0].display());
    }
    if input.sanitized > 0 {
        eprintln!("relume: note: --sanitize set {} NaN, Inf or negative pixels to 0", input.sanitized);
    }
}

/// `relume probe info`
pub fn info(args: &InfoArgs) -> Result<()> {
    // Counting bad pixels is part of the report, so keep them rather than fail.
    let input = load(&args.file, &args.input, BadPixelPolicy::Keep)?;
    report_warnings(&input);
    let probe = &input.probe;
    let mut stats = probe.stats();
    // Count over the whole file, as read: a cross's empty tiles and a ball's corners too.
    stats.nan = input.bad.nan;
    stats.inf = input.bad.inf;
    stats.negative = input.bad.negative;
    let d = stats.brightest_direction;
    let chroma = input.chromaticities.map(|c| {
        json!({"red": c.red, "green": c.green, "blue": c.blue, "white": c.white, "rec709": c.is_rec709()})
    });
    if args.json {
        let obj = json!({
            "file": args.file.display().to_string(),
            "format": input.format.name(),
            "mapping": probe.mapping().name(),
            "width": probe.image().width(),
            "height": probe.image().height(),
            "channels": 3,
            "valid_pixels": stats.valid_pixels,
            "min": stats.min,
            "max": stats.max,
            "mean": stats.mean,
            "power": stats.power,
            "brightest_direction": [d.x(), d.y(), d.z()],
            "nan": stats.nan,
            "inf": stats.inf,
            "negative": stats.negative,
            "chromaticities": chroma,
            "warnings": input.warnings,
        });
        println!("{}", serde_json::to_string_pretty(&obj)?);
        return Ok(());
    }
    println!("file:        {}", args.file.display());
    println!("format:      {}", input.format.name());
    println!("mapping:     {}", probe.mapping().name());
    println!(
        "size:        {}x{}, 3 channels, {} valid pixels",
        probe.image().width(),
        probe.image().height(),
        stats.valid_pixels
    );
    let f = |v: [f64; 3]| format!("{:.6e} {:.6e} {:.6e}", v[0], v[1], v[2]);
    println!("min:         {}", f(stats.min));
    println!("max:         {}", f(stats.max));
    println!("mean:        {}", f(stats.mean));
    println!("power:       {}  (∫L dΩ, W/m² per channel unit)", f(stats.power));
    println!("brightest:   ({:.4}, {:.4}, {:.4})", d.x(), d.y(), d.z());
    println!("bad pixels:  {} NaN, {} Inf, {} negative", stats.nan, stats.inf, stats.negative);
    if let Some(c) = input.chromaticities {
        println!(
            "primaries:   red {:?} green {:?} blue {:?} white {:?}{}",
            c.red,
            c.green,
            c.blue,
            c.white,
            if c.is_rec709() { " (Rec.709)" } else { " (not Rec.709)" }
        );
    }
    Ok(())
}

/// Parses `N` or `WxH` for the given mapping.
pub fn parse_size(text: &str, mapping: Mapping) -> Result<(usize, usize)> {
    let parse = |t: &str| t.trim().parse::<usize>().ok().filter(|&v| v > 0 && v <= 1 << 16);
    let (w, h) = match text.split_once(['x', 'X']) {
        Some((w, h)) => match (parse(w), parse(h)) {
            (Some(w), Some(h)) => (w, h),
            _ => bail!("--size {text:?}: expected N or WxH with sides from 1 to 65536"),
        },
        None => match parse(text) {
            Some(n) => mapping.size_for(n),
            None => bail!("--size {text:?}: expected N or WxH with sides from 1 to 65536"),
        },
    };
    mapping.check_size(w, h).map_err(|e| anyhow::anyhow!("--size {text}: {e}"))?;
    Ok((w, h))
}

/// The output size that keeps about the source's angular resolution.
fn default_size(src: &Probe, mapping: Mapping) -> (usize, usize) {
    let valid = src.geometry().validity_mask().iter().filter(|v| **v).count() as f64;
    let n = match mapping {
        Mapping::LatLong => (2.0 * valid).sqrt(),
        Mapping::MirrorBall | Mapping::Angular => (valid * 4.0 / std::f64::consts::PI).sqrt(),
        _ => (valid / 6.0).sqrt(),
    };
    mapping.size_for((n.round() as usize).max(2))
}

/// Fails when `output` is one of `inputs`, even through another spelling of the path.
pub fn refuse_overwrite(output: &Path, inputs: &[PathBuf]) -> Result<()> {
    let canon = |p: &Path| -> Option<PathBuf> {
        let parent = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
            _ => std::env::current_dir().ok()?,
        };
        Some(parent.join(p.file_name()?))
    };
    let out = canon(output);
    for input in inputs {
        if out.is_some() && canon(input) == out {
            bail!("{}: the output would overwrite the input; choose another -o path", output.display());
        }
    }
    Ok(())
}

/// `relume probe convert`
pub fn convert(args: &ConvertArgs) -> Result<()> {
    let input = load(&args.input_file, &args.input, BadPixelPolicy::Reject)?;
    report_warnings(&input);
    let to = Mapping::from(args.to);
    let (w, h) = match &args.size {
        Some(s) => parse_size(s, to)?,
        None => default_size(&input.probe, to),
    };
    let outputs =
        if to == Mapping::CubeFaces { face_paths(&args.output)? } else { vec![args.output.clone()] };
    for out in &outputs {
        refuse_overwrite(out, &input.files)?;
    }
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!("resampling to {} {w}x{h}", to.name()));
    spinner.enable_steady_tick(std::time::Duration::from_millis(100));
    let world_from_out = LatLongConvention::from(args.to_convention).rotation();
    let converted = input.probe.resample(to, w, h, world_from_out)?;
    spinner.finish_and_clear();
    let options = WriteOptions {
        pixel_type: match args.pixel_type {
            PixelTypeArg::Float => io::PixelType::F32,
            PixelTypeArg::Half => io::PixelType::F16,
        },
        mapping: Some(to),
        exposure: args.exposure,
        tonemap: args.tonemap.into(),
    };
    if to == Mapping::CubeFaces {
        let n = w;
        for (i, out) in outputs.iter().enumerate() {
            let face = HdrImage::new(n, n, converted.image().pixels()[i * n * n..(i + 1) * n * n].to_vec())?;
            io::write_image(out, &face, &WriteOptions { mapping: None, ..options })?;
        }
    } else {
        io::write_image(&args.output, converted.image(), &options)?;
    }
    let before = input.probe.stats().power;
    let after = converted.stats().power;
    eprintln!(
        "relume: wrote {} ({} {w}x{h}); power {:.4e} -> {:.4e} (green, {:+.3}%)",
        args.output.display(),
        to.name(),
        before[1],
        after[1],
        100.0 * (after[1] - before[1]) / before[1].max(1e-30)
    );
    Ok(())
}
