//! Spot against Mitsuba's shadowed bake: the albedo from `kiara_1_dawn_vis_L.exr` divided by
//! E_vis/π, against the true albedo, with the visibility pass's counts and time.
//!
//! `cargo run --release -p relume-visibility --example spot_bake`

use glam::Vec3;
use relume_prefilter::{ExactIrradiance, Irradiance};
use relume_probe::io::{ReadOptions, read_image};
use relume_probe::{Direction, Mapping, Probe, Rotation};
use relume_raster::{LoadOptions, NormalSource, RasterOptions, UvRange, load, rasterize};
use relume_visibility::{Lights, Mode, Occluders, texel_visibility};

fn main() {
    let (Some(dir), Some(probe_path)) = (
        relume_testkit::shared("refs/bake/spot"),
        relume_testkit::shared("probes/polyhaven_1k/kiara_1_dawn_1k.hdr"),
    ) else {
        return;
    };
    let read = |p: &std::path::Path| read_image(p, &ReadOptions::default()).unwrap().image;
    let mesh =
        load(&dir.join("mesh_used.obj"), &LoadOptions { normals: NormalSource::File, ..Default::default() })
            .unwrap();
    let raster = rasterize(
        &mesh,
        &RasterOptions { gutter: 0, uv_range: UvRange::Wrap, ..RasterOptions::new(512, 512) },
    )
    .unwrap();
    let probe = Probe::new(read(&probe_path), Mapping::LatLong, Rotation::IDENTITY).unwrap();
    let start = std::time::Instant::now();
    let occluders = Occluders::new(&mesh).unwrap();
    let lights = Lights::from_probe(&probe).unwrap();
    let vis = texel_visibility(&occluders, &mesh, &raster, &lights, Mode::On);
    println!(
        "{:?} in {:?} ({} lights, {} compact), build {:?}",
        vis.stats,
        start.elapsed(),
        lights.len(),
        lights.compact,
        occluders.build_time
    );
    let exact = ExactIrradiance::new(&probe, 2).unwrap();
    let (l_vis, l_novis, truth, mask) = (
        read(&dir.join("kiara_1_dawn_vis_L.exr")),
        read(&dir.join("kiara_1_dawn_novis_L.exr")),
        read(&dir.join("texel_albedo.exr")),
        read(&dir.join("texel_mask.exr")),
    );
    for (name, l, with) in
        [("novis off", &l_novis, false), ("vis off", &l_vis, false), ("vis on", &l_vis, true)]
    {
        let mut errors = Vec::new();
        for i in 0..512 * 512 {
            if !raster.is_covered(i) || raster.coverage[i] < 1.0 || mask.pixels()[i][0] < 0.999 {
                continue;
            }
            let Some(n) = Direction::new(Vec3::from(raster.normal[i])) else { continue };
            let mut e = exact.eval(n);
            if with {
                for c in 0..3 {
                    e[c] -= vis.blocked[i][c];
                }
            }
            for c in 0..3 {
                let t = truth.pixels()[i][c];
                if t > 0.05 && e[c] > 0.0 {
                    errors.push(((l.pixels()[i][c] / e[c] - t) / t).abs() as f64);
                }
            }
        }
        errors.sort_by(f64::total_cmp);
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        println!(
            "{name}: mean {:.4} p95 {:.4} ({} values)",
            mean,
            errors[errors.len() * 95 / 100],
            errors.len()
        );
    }
}
