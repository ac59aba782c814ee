//! The stages built so far, together, against an independent renderer: Mitsuba 3's UV-space
//! bake of Spot under `kiara_1_dawn_1k.hdr` (`../shared/data/refs/bake/spot/`).
//!
//! relume rasterises the same mesh, prefilters the same probe exactly, and divides the baked
//! radiance by E/π (the paper's eq. 2 with Le = 0). Where the bake ignored self-shadowing, as
//! the paper does, the quotient must be the true albedo to within the renderer's noise.

use std::path::Path;

use relume_prefilter::{ExactIrradiance, Irradiance};
use relume_probe::io::{self, ReadOptions};
use relume_probe::{Direction, Mapping, Probe, Rotation};
use relume_raster::{LoadOptions, NormalSource, RasterOptions, UvRange, load, rasterize};

fn image(path: &Path) -> relume_probe::HdrImage {
    io::read_image(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")).image
}

/// Mean and 95th percentile of |ρ − ρ_true| / ρ_true over interior texels with ρ_true > 0.05.
fn albedo_error(radiance: &str) -> Option<(f64, f64)> {
    let dir = relume_testkit::shared("refs/bake/spot")?;
    let probe_path = relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr")?;
    let mesh = load(
        &dir.join("mesh_used.obj"),
        &LoadOptions { normals: NormalSource::File, ..LoadOptions::default() },
    )
    .unwrap();
    let raster = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: UvRange::Wrap, ..RasterOptions::new(512, 512) },
    )
    .unwrap();
    let l = image(&dir.join(radiance));
    let truth = image(&dir.join("texel_albedo.exr"));
    let mask = image(&dir.join("texel_mask.exr"));
    let probe = Probe::new(image(&probe_path), Mapping::LatLong, Rotation::IDENTITY).unwrap();
    // Level 3 (2^13 sources) is within 0.11% of level 0 on this probe (speed-accuracy.json) and
    // keeps the test quick.
    let exact = ExactIrradiance::new(&probe, 3).unwrap();
    let (mut texels, mut normals) = (Vec::new(), Vec::new());
    for i in 0..512 * 512 {
        if !raster.is_covered(i) || raster.coverage[i] < 1.0 || mask.pixels()[i][0] < 0.999 {
            continue;
        }
        if let Some(n) = Direction::new(glam::Vec3::from(raster.normal[i])) {
            texels.push(i);
            normals.push(n);
        }
    }
    let e = exact.eval_batch(&normals);
    let mut errors = Vec::new();
    for (k, &i) in texels.iter().enumerate() {
        let (t, lv) = (truth.pixels()[i], l.pixels()[i]);
        for c in 0..3 {
            if t[c] > 0.05 {
                errors.push(((lv[c] / e[k][c] - t[c]) / t[c]).abs() as f64);
            }
        }
    }
    assert!(texels.len() > 100_000, "{} interior texels", texels.len());
    errors.sort_by(f64::total_cmp);
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    Some((mean, errors[errors.len() * 95 / 100]))
}

#[test]
fn dividing_the_unshadowed_bake_by_irradiance_recovers_the_albedo() {
    let Some((mean, p95)) = albedo_error("kiara_1_dawn_novis_L.exr") else { return };
    eprintln!("no-shadow bake: albedo error mean {mean:.4}, p95 {p95:.4}");
    // The bake's noise is 0.35–0.5% per texel (its README); measured here: mean 0.58%.
    assert!(mean < 0.015 && p95 < 0.03, "mean {mean}, p95 {p95}");
}

#[test]
fn the_shadowed_bake_shows_what_ignoring_visibility_costs() {
    let Some((clean, _)) = albedo_error("kiara_1_dawn_novis_L.exr") else { return };
    let Some((mean, p95)) = albedo_error("kiara_1_dawn_vis_L.exr") else { return };
    eprintln!("shadowed bake: albedo error mean {mean:.4}, p95 {p95:.4} (the paper's no-shadow assumption)");
    // Self-shadowing only removes light, so the paper's model under-reads albedo there.
    assert!(mean > 2.0 * clean, "mean {mean} vs {clean}");
}
