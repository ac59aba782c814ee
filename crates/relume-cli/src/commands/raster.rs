//! `relume raster`: a mesh rasterised in UV space, written as images and a report.

use anyhow::Result;
use relume_probe::io::WriteOptions;
use relume_probe::{HdrImage, color::Tonemap};
use relume_raster::{Positions, RasterStats, UvRaster};
use serde::Serialize;

use crate::args::RasterArgs;
use crate::inputs;
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::report::{counted, show_warnings};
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
    memory: memory::MemoryReport,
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

/// The files `relume raster` writes into its folder.
const FILES: [(&str, Kind); 6] = [
    ("position.exr", Kind::Image),
    ("normal.exr", Kind::Image),
    ("coverage.png", Kind::Image),
    ("triangle_id.png", Kind::Image),
    ("overlap.png", Kind::Image),
    ("report.json", Kind::Other),
];

/// The raster's images into `out`.
fn write_images(r: &UvRaster, out: &std::path::Path, outputs: &Outputs) -> Result<()> {
    let (w, h) = (r.width, r.height);
    let exr = WriteOptions::default();
    let png = WriteOptions { tonemap: Tonemap::Clamp, ..WriteOptions::default() };
    outputs.write_image(&out.join("position.exr"), &image(w, h, |i| r.position[i]), &exr)?;
    outputs.write_image(&out.join("normal.exr"), &image(w, h, |i| r.normal[i]), &exr)?;
    outputs.write_image(&out.join("coverage.png"), &image(w, h, |i| [r.coverage[i]; 3]), &png)?;
    let ids = image(w, h, |i| r.triangle(i).map_or([0.0; 3], false_colour));
    outputs.write_image(&out.join("triangle_id.png"), &ids, &png)?;
    let overlap = image(w, h, |i| [if r.overlap[i] { 1.0 } else { 0.0 }; 3]);
    outputs.write_image(&out.join("overlap.png"), &overlap, &png)?;
    Ok(())
}

/// What rasterising needs at its peak: the mesh, the raster and one image being written, which
/// is the image and the encoder's copy of it (the gutter's flags are less). Spot at 4096²:
/// 1.05 GiB measured, 0.91 GiB estimated.
fn estimate(mesh_path: &std::path::Path, (w, h): (usize, usize), limit: memory::Bytes) -> memory::Estimate {
    let texels = (w * h) as u64;
    let per_texel = memory::RASTER_PER_TEXEL + 2 * memory::IMAGE_PER_PIXEL;
    let size = memory::MeshSize::of(mesh_path);
    let mesh = size.cost() + size.rasterising();
    let advice =
        memory::advice(limit, mesh, per_texel, |side| format!("a smaller --size would fit ({side} or less)"));
    memory::Estimate::new(
        mesh,
        per_texel * texels,
        format!("rasterising {} into {w}x{h} texels", mesh_path.display()),
        advice,
    )
}

/// `relume raster`
pub fn run(args: &RasterArgs) -> Result<()> {
    let out = &args.output;
    let files: Vec<std::path::PathBuf> = FILES.iter().map(|(f, _)| out.join(f)).collect();
    let planned: Vec<(&std::path::Path, Kind)> =
        files.iter().zip(FILES).map(|(p, (_, k))| (p.as_path(), k)).collect();
    let outputs = Outputs::plan_in(&planned, &[args.mesh().to_path_buf()], &[out])?;
    let size = args.size.square_or_exact();
    let estimate = estimate(args.mesh(), size, args.resources.limit());
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(3);
    let mesh = stages.run("load", "loading", || inputs::mesh(args.mesh(), &args.input))?;
    let r = stages.run("raster", "rasterising", || {
        inputs::raster(&mesh, args.mesh(), &args.input, size, (args.gutter.gutter, Positions::Keep))
    })?;
    let mut warnings = inputs::mesh_warnings(&mesh, args.mesh());
    warnings.extend(inputs::raster_warnings(&r, &args.input));
    stages.run("write", "writing", || write_images(&r, out, &outputs))?;
    let s: RasterStats = r.stats;
    let report = RasterReport {
        mesh: args.mesh().display().to_string(),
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
        memory: memory::MemoryReport::now(estimate.bytes, args.resources.limit()),
        timings_ms: stages.finish(),
    };
    outputs.write_json(&out.join("report.json"), &report)?;
    outputs.commit()?;
    show_warnings(&warnings);
    say!(
        "relume: {}, {} covered, {} overlapping, {} skipped -> {}",
        counted(s.triangles, "triangle"),
        counted(s.texels_covered, "texel"),
        s.texels_overlapping,
        counted(s.degenerate_triangles, "degenerate triangle"),
        out.display()
    );
    Ok(())
}
