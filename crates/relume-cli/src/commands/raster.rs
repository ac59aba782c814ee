//! `relume raster`: a mesh rasterised in UV space, written as images and a report.

use anyhow::{Context, Result};
use relume_probe::io::{self, WriteOptions};
use relume_probe::{HdrImage, color::Tonemap};
use relume_raster::{NO_TRIANGLE, RasterStats, UvRaster};
use serde::Serialize;

use crate::args::RasterArgs;
use crate::inputs;
use crate::report::{show_warnings, write_json};
use crate::stages::{Stages, Timings};

/// The `report.json` of `relume raster`.
#[derive(Serialize)]
struct RasterReport {
    mesh: String,
    width: usize,
    height: usize,
    vertices: usize,
    triangles: usize,
    texels_covered: usize,
    texels_partial: usize,
    texels_gutter: usize,
    texels_overlapping: usize,
    degenerate_triangles: usize,
    uv_out_of_range: usize,
    triangles_crossing_border: usize,
    normals_from_file: bool,
    warnings: Vec<String>,
    timings_ms: Timings,
}

fn image(w: usize, h: usize, f: impl Fn(usize) -> [f32; 3]) -> HdrImage {
    HdrImage::from_fn(w, h, |x, y| f(y * w + x))
}

/// A stable false colour for a triangle index.
fn false_colour(id: u32) -> [f32; 3] {
    let mut z = id as u64 ^ 0x9e37_79b9_7f4a_7c15;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    [(z & 0xff) as f32, ((z >> 8) & 0xff) as f32, ((z >> 16) & 0xff) as f32].map(|c| 0.15 + 0.85 * c / 255.0)
}

/// The raster's images into `out`.
fn write_images(r: &UvRaster, out: &std::path::Path) -> Result<()> {
    let (w, h) = (r.width, r.height);
    let exr = WriteOptions::default();
    let png = WriteOptions { tonemap: Tonemap::Clamp, ..WriteOptions::default() };
    io::write_image(&out.join("position.exr"), &image(w, h, |i| r.position[i]), &exr)?;
    io::write_image(&out.join("normal.exr"), &image(w, h, |i| r.normal[i]), &exr)?;
    io::write_image(&out.join("coverage.png"), &image(w, h, |i| [r.coverage[i]; 3]), &png)?;
    let ids =
        image(w, h, |i| if r.triangle[i] == NO_TRIANGLE { [0.0; 3] } else { false_colour(r.triangle[i]) });
    io::write_image(&out.join("triangle_id.png"), &ids, &png)?;
    let overlap = image(w, h, |i| [if r.overlap[i] { 1.0 } else { 0.0 }; 3]);
    io::write_image(&out.join("overlap.png"), &overlap, &png)?;
    Ok(())
}

/// `relume raster`
pub fn run(args: &RasterArgs) -> Result<()> {
    let stages = Stages::new(3);
    let size = args.size.square_or_exact();
    let mesh = stages.run("load", "loading", || inputs::mesh(&args.mesh, &args.input))?;
    let r = stages.run("raster", "rasterising", || {
        inputs::raster(&mesh, &args.mesh, &args.input, size, args.gutter.gutter)
    })?;
    let mut warnings = inputs::mesh_warnings(&mesh, &args.mesh);
    warnings.extend(inputs::raster_warnings(&r, &args.input));
    let out = &args.output;
    stages.run("write", "writing", || -> Result<()> {
        std::fs::create_dir_all(out)
            .with_context(|| format!("{}: cannot create the folder", out.display()))?;
        write_images(&r, out)
    })?;
    let s: RasterStats = r.stats;
    let report = RasterReport {
        mesh: args.mesh.display().to_string(),
        width: size.0,
        height: size.1,
        vertices: s.vertices,
        triangles: s.triangles,
        texels_covered: s.texels_covered,
        texels_partial: s.texels_partial,
        texels_gutter: s.texels_gutter,
        texels_overlapping: s.texels_overlapping,
        degenerate_triangles: s.degenerate_triangles,
        uv_out_of_range: s.uv_out_of_range,
        triangles_crossing_border: s.triangles_crossing_border,
        normals_from_file: mesh.normals_from_file,
        warnings: warnings.clone(),
        timings_ms: stages.finish(),
    };
    write_json(&out.join("report.json"), &report)?;
    show_warnings(&warnings);
    eprintln!(
        "relume: {} triangles, {} texels covered, {} overlapping, {} degenerate triangles skipped -> {}",
        s.triangles,
        s.texels_covered,
        s.texels_overlapping,
        s.degenerate_triangles,
        out.display()
    );
    Ok(())
}
