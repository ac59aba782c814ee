//! `relume raster`: a mesh rasterised in UV space, written as images and a report.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use relume_probe::io::{self, WriteOptions};
use relume_probe::{HdrImage, color::Tonemap};
use relume_raster::{LoadOptions, Mesh, NO_TRIANGLE, NormalSource, RasterOptions, UvRange, UvRaster};
use serde_json::json;

use crate::args::{MeshInput, NormalsArg, RasterArgs};

/// Loads the mesh the arguments name.
pub fn load_mesh(path: &Path, input: &MeshInput) -> Result<Mesh> {
    let options = LoadOptions {
        object: input.object.clone(),
        uv_set: input.uv_set,
        normals: match input.normals {
            NormalsArg::Auto => NormalSource::Auto,
            NormalsArg::File => NormalSource::File,
            NormalsArg::Smooth => NormalSource::Smooth,
            NormalsArg::Flat => NormalSource::Flat,
        },
        max_triangles: input.max_triangles,
    };
    let mesh = relume_raster::load(path, &options)?;
    for w in &mesh.warnings {
        eprintln!("relume: warning: {}: {w}", path.display());
    }
    Ok(mesh)
}

/// Parses `N` or `WxH` for a texture.
pub fn texture_size(text: &str) -> Result<(usize, usize)> {
    let parse = |t: &str| t.trim().parse::<usize>().ok().filter(|&v| v > 0 && v <= 1 << 15);
    match text.split_once(['x', 'X']) {
        Some((w, h)) => match (parse(w), parse(h)) {
            (Some(w), Some(h)) => Ok((w, h)),
            _ => bail!("--size {text:?}: expected N or WxH with sides from 1 to 32768"),
        },
        None => parse(text)
            .map(|n| (n, n))
            .with_context(|| format!("--size {text:?}: expected N or WxH with sides from 1 to 32768")),
    }
}

/// Rasterises with the arguments' options; the error names the mesh file.
pub fn rasterize(
    mesh: &Mesh,
    path: &Path,
    input: &MeshInput,
    size: (usize, usize),
    gutter: usize,
) -> Result<UvRaster> {
    let options = RasterOptions {
        uv_range: if input.uv_wrap { UvRange::Wrap } else { UvRange::Reject },
        gutter,
        ..RasterOptions::new(size.0, size.1)
    };
    relume_raster::rasterize(mesh, &options).with_context(|| format!("{}: rasterising", path.display()))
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

/// `relume raster`
pub fn run(args: &RasterArgs) -> Result<()> {
    let t0 = Instant::now();
    let size = texture_size(&args.size)?;
    let mesh = load_mesh(&args.mesh, &args.input)?;
    let t_load = t0.elapsed();
    let t1 = Instant::now();
    let r = rasterize(&mesh, &args.mesh, &args.input, size, args.gutter)?;
    let t_raster = t1.elapsed();
    let t2 = Instant::now();
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("{}: cannot create the folder", args.output.display()))?;
    let (w, h) = size;
    let out = &args.output;
    let exr = WriteOptions::default();
    let png = WriteOptions { tonemap: Tonemap::Clamp, ..WriteOptions::default() };
    io::write_image(&out.join("position.exr"), &image(w, h, |i| r.position[i]), &exr)?;
    io::write_image(&out.join("normal.exr"), &image(w, h, |i| r.normal[i]), &exr)?;
    io::write_image(&out.join("coverage.png"), &image(w, h, |i| [r.coverage[i]; 3]), &png)?;
    let ids =
        image(w, h, |i| if r.triangle[i] == NO_TRIANGLE { [0.0; 3] } else { false_colour(r.triangle[i]) });
    io::write_image(&out.join("triangle_id.png"), &ids, &png)?;
    io::write_image(
        &out.join("overlap.png"),
        &image(w, h, |i| [if r.overlap[i] { 1.0 } else { 0.0 }; 3]),
        &png,
    )?;
    let t_write = t2.elapsed();
    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    let s = r.stats;
    let report = json!({
        "mesh": args.mesh.display().to_string(),
        "width": w, "height": h,
        "vertices": s.vertices, "triangles": s.triangles,
        "texels_covered": s.texels_covered, "texels_partial": s.texels_partial, "texels_gutter": s.texels_gutter,
        "texels_overlapping": s.texels_overlapping, "degenerate_triangles": s.degenerate_triangles,
        "uv_out_of_range": s.uv_out_of_range, "normals_from_file": mesh.normals_from_file,
        "warnings": mesh.warnings,
        "timings_ms": {"load": ms(t_load), "raster": ms(t_raster), "write": ms(t_write), "total": ms(t0.elapsed())},
    });
    crate::report::write_json(&out.join("report.json"), &report)?;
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
