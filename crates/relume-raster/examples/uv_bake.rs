//! Rasterises a mesh in UV space and prints what every texel learned:
//! `cargo run -p relume-raster --example uv_bake [MESH.obj|.glb]` (a UV sphere without one).

use relume_raster::{LoadOptions, RasterOptions, UvRange, load, rasterize, uv_sphere};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mesh = match std::env::args().nth(1) {
        Some(path) => load(std::path::Path::new(&path), &LoadOptions::default())?,
        None => uv_sphere(32, 64),
    };
    let options = RasterOptions { uv_range: UvRange::Wrap, ..RasterOptions::new(256, 128) };
    let raster = rasterize(&mesh, &options)?;
    let s = raster.stats;
    println!(
        "{} triangles: {} texels covered, {} on edges, {} in the gutter, {} overlapping",
        s.triangles, s.texels_covered, s.texels_partial, s.texels_gutter, s.texels_overlapping
    );
    let centre = 64 * 256 + 128;
    println!("the centre texel is at {:?} with normal {:?}", raster.position[centre], raster.normal[centre]);
    Ok(())
}
