//! `relume hdr merge`: bracketed photos into one HDR image.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use relume_capture::{Bracket, Clipping, Exposure, MergeOptions, Merged, Response, ResponseChoice};
use relume_probe::io::WriteOptions;
use serde::Serialize;

use crate::args::HdrMergeArgs;
use crate::outputs::{Kind, Outputs};
use crate::report::show_warnings;
use crate::stages::{Stages, Timings};
use crate::values::ResponseArg;

/// One photo in the report.
#[derive(Serialize)]
struct PhotoReport {
    file: String,
    seconds: f64,
    f_number: Option<f64>,
    iso: Option<f64>,
    /// t·ISO/N² (time alone unless every photo has both).
    relative_exposure: f64,
    /// The photo's pixel (x + dx, y + dy) lands on the output's (x, y).
    shift: [i32; 2],
}

/// `relume hdr merge --report`.
#[derive(Serialize)]
struct MergeReport {
    output: String,
    width: usize,
    height: usize,
    units: &'static str,
    reference: String,
    photos: Vec<PhotoReport>,
    response: ResponseReport,
    clipping: ClippingReport,
    warnings: Vec<String>,
    timings_ms: Timings,
}

#[derive(Serialize)]
struct ResponseReport {
    origin: relume_capture::response::Origin,
    bits: u8,
    lambda: Option<f64>,
    samples: usize,
    /// The linear value of every code, R, G, B.
    curves: [Vec<f32>; 3],
}

#[derive(Serialize)]
struct ClippingReport {
    /// Pixels clipped in every photo: their values are lower bounds.
    clipped_pixels: usize,
    clipped_share_of_image: f64,
    /// The least share of the image's light in those pixels.
    clipped_share_of_light: f64,
    /// Pixels black in every photo: set to 0.
    dark_pixels: usize,
}

/// The exposures: `--exposures`, or each photo's EXIF.
fn exposures(args: &HdrMergeArgs) -> Result<Vec<Exposure>> {
    if let Some(times) = &args.exposures {
        if times.0.len() != args.photos.len() {
            bail!(
                "--exposures gives {} times for {} photos; give one per photo, in order",
                times.0.len(),
                args.photos.len()
            );
        }
        return Ok(times.0.iter().map(|&t| Exposure::seconds(t)).collect());
    }
    args.photos
        .iter()
        .map(|p| {
            let exposure = relume_capture::read_exif(p)?.with_context(|| {
                format!(
                    "{}: no exposure time in its EXIF; give --exposures T1,T2,... in seconds, one per photo",
                    p.display()
                )
            })?;
            // A corrupt tag can record a time no shutter has: the EXIF is what is wrong, and
            // --exposures replaces it.
            exposure.check(&p.display().to_string()).map_err(|e| {
                anyhow::anyhow!("{e} (from its EXIF); --exposures T1,T2,... gives the times instead")
            })?;
            Ok(exposure)
        })
        .collect()
}

/// The response `--response` names, or the one chosen by the photos' depth.
fn response_choice(args: &HdrMergeArgs) -> Result<ResponseChoice> {
    let recover = ResponseChoice::Recover { lambda: args.lambda, samples: args.samples };
    Ok(match &args.response {
        None => ResponseChoice::ByDepth { lambda: args.lambda, samples: args.samples },
        Some(ResponseArg::Recover) => recover,
        Some(ResponseArg::Srgb) => ResponseChoice::Known(Response::srgb(photo_bits(&args.photos[0])?)),
        Some(ResponseArg::Linear) => ResponseChoice::Known(Response::linear(photo_bits(&args.photos[0])?)),
        Some(ResponseArg::File(path)) => ResponseChoice::Known(read_response(path)?),
    })
}

/// The bit depth of a photo, from its header.
fn photo_bits(path: &Path) -> Result<u8> {
    let reader = image::ImageReader::open(path)
        .with_context(|| format!("{}: cannot read", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let decoder = image::ImageDecoder::color_type(
        &reader.into_decoder().with_context(|| format!("{}: not a readable photo", path.display()))?,
    );
    Ok(if decoder.bytes_per_pixel() / decoder.channel_count() >= 2 { 16 } else { 8 })
}

fn read_response(path: &Path) -> Result<Response> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read the response", path.display()))?;
    let response: Response = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a response file saved by --save-response", path.display()))?;
    Ok(response)
}

/// `relume hdr merge`
pub fn merge(args: &HdrMergeArgs) -> Result<()> {
    let mut planned = vec![(args.output.as_path(), Kind::Hdr)];
    planned.extend(args.save_response.iter().map(|p| (p.as_path(), Kind::Other)));
    planned.extend(args.report.report.iter().map(|p| (p.as_path(), Kind::Other)));
    let mut inputs: Vec<PathBuf> = args.photos.clone();
    if let Some(ResponseArg::File(f)) = &args.response {
        inputs.push(f.clone());
    }
    let outputs = Outputs::plan(&planned, &inputs)?;
    let exposures = exposures(args)?;
    let choice = response_choice(args)?;
    let stages = Stages::new(2);
    let names: Vec<String> = args.photos.iter().map(|p| p.display().to_string()).collect();
    let max = args.images.max_pixels;
    let load = |i: usize| relume_capture::read_photo(&args.photos[i], max);
    let bracket = Bracket { names: &names, exposures: &exposures, load: &load };
    let options = MergeOptions { response: choice, align_levels: if args.no_align { 0 } else { 6 } };
    let merged = stages
        .run("merge", &format!("merging {} photos", names.len()), || {
            relume_capture::merge(&bracket, &options)
        })
        .map_err(|e| match &args.response {
            Some(ResponseArg::File(f)) if e.kind() == relume_probe::ErrorKind::WrongShape => {
                anyhow::Error::new(e).context(format!("--response {}", f.display()))
            }
            _ => anyhow::Error::new(e),
        })?;
    let mut warnings = merge_warnings(args, &exposures, &merged);
    warnings.extend(crate::outputs::unused_output_flags(&[&args.output], None, args.pixel_type));
    show_warnings(&warnings);
    stages.run("write", "writing", || -> Result<()> {
        let options = WriteOptions {
            pixel_type: args.pixel_type.unwrap_or_default().into(),
            ..WriteOptions::default()
        };
        outputs.write_image(&args.output, &merged.image, &options)?;
        if let Some(path) = &args.save_response {
            outputs.write_json(path, &merged.response)?;
        }
        Ok(())
    })?;
    let report = merge_report(args, &exposures, &merged, warnings, stages.finish());
    if let Some(path) = &args.report.report {
        outputs.write_json(path, &report)?;
    }
    outputs.commit()?;
    print_summary(args, &report, &merged);
    Ok(())
}

/// Clipping, darkness, and mixed camera settings, in words.
fn merge_warnings(args: &HdrMergeArgs, exposures: &[Exposure], merged: &Merged) -> Vec<String> {
    let mut out = Vec::new();
    let Clipping { clipped, dark, clipped_share, pixels } = merged.clipping;
    let shortest = exposures.iter().map(|e| e.seconds).fold(f64::INFINITY, f64::min);
    if clipped > 0 && !args.allow_clipped {
        out.push(format!(
            "CLIPPED: {clipped} pixels ({:.3}% of the image) are clipped even in the shortest exposure ({}); their values are only lower bounds, and they hold at least {:.1}% of the image's light, probably far more. Add a shorter exposure (a sun needs 1/4000 s and f/16 or an ND filter), or --allow-clipped to accept it",
            100.0 * clipped as f64 / pixels as f64,
            seconds_text(shortest),
            100.0 * clipped_share
        ));
    }
    if dark > 0 {
        out.push(format!("{dark} pixels are black in every photo and are set to 0"));
    }
    let settings: Vec<(Option<f64>, Option<f64>)> = exposures.iter().map(|e| (e.f_number, e.iso)).collect();
    if settings.windows(2).any(|w| w[0] != w[1]) {
        let used = if relume_capture::all_have_settings(exposures) {
            "they enter the relative exposure t·ISO/N²"
        } else {
            "some photos lack them, so times alone are compared"
        };
        out.push(format!("the photos differ in aperture or ISO; {used}"));
    }
    out
}

fn seconds_text(s: f64) -> String {
    if s < 1.0 { format!("1/{:.0} s", 1.0 / s) } else { format!("{s} s") }
}

fn merge_report(
    args: &HdrMergeArgs,
    exposures: &[Exposure],
    merged: &Merged,
    warnings: Vec<String>,
    timings: Timings,
) -> MergeReport {
    let photos = args
        .photos
        .iter()
        .zip(exposures)
        .zip(merged.relative.iter().zip(&merged.shifts))
        .map(|((p, e), (r, s))| PhotoReport {
            file: p.display().to_string(),
            seconds: e.seconds,
            f_number: e.f_number,
            iso: e.iso,
            relative_exposure: *r,
            shift: [s.0, s.1],
        })
        .collect();
    let c = merged.clipping;
    MergeReport {
        output: args.output.display().to_string(),
        width: merged.image.width(),
        height: merged.image.height(),
        units: "linear value per second of the longest exposure (its own value over its own time)",
        reference: args.photos[merged.reference].display().to_string(),
        photos,
        response: ResponseReport {
            origin: merged.response.origin,
            bits: merged.response.bits,
            lambda: merged.response.lambda,
            samples: merged.samples,
            curves: merged.response.curves.clone(),
        },
        clipping: ClippingReport {
            clipped_pixels: c.clipped,
            clipped_share_of_image: c.clipped as f64 / c.pixels.max(1) as f64,
            clipped_share_of_light: c.clipped_share,
            dark_pixels: c.dark,
        },
        warnings,
        timings_ms: timings,
    }
}

fn print_summary(args: &HdrMergeArgs, report: &MergeReport, merged: &Merged) {
    let shifts: Vec<String> =
        report.photos.iter().map(|p| format!("{:+},{:+}", p.shift[0], p.shift[1])).collect();
    let response = match merged.response.origin {
        relume_capture::response::Origin::Recovered if merged.samples == 0 => {
            "recovered earlier, read from --response".into()
        }
        relume_capture::response::Origin::Recovered => format!(
            "recovered from {} patches (λ = {})",
            merged.samples,
            merged.response.lambda.unwrap_or(0.0)
        ),
        relume_capture::response::Origin::Srgb => "sRGB".into(),
        relume_capture::response::Origin::Linear => "linear".into(),
    };
    say!(
        "relume: wrote {} ({}x{}) from {} photos; response {response}; aligned to {} (shifts {}); {} pixels clipped in every photo, {} black",
        args.output.display(),
        report.width,
        report.height,
        report.photos.len(),
        report.reference,
        shifts.join(" "),
        report.clipping.clipped_pixels,
        report.clipping.dark_pixels
    );
}
