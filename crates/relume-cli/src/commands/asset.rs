//! `relume asset`: a mesh and its diffuse maps, one per texture page, as one binary glTF.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use relume_probe::HdrImage;
use relume_raster::{Mesh, Positions};

use crate::args::{AssetArgs, MeshInput};
use crate::inputs;
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::report::show_warnings;
use crate::values::ClipLevel;

/// The flags that read each page's faces, with the page's diffuse map: one page for
/// `--albedo`, one per `--page`.
fn parts(args: &AssetArgs) -> Vec<(MeshInput, &Path)> {
    if let Some(albedo) = &args.albedo {
        return vec![(args.mesh_input.clone(), albedo.as_path())];
    }
    args.page.iter().map(|p| (args.mesh_input.page(&p.faces), p.file.as_path())).collect()
}

/// One page's name, faces and diffuse map.
type Part = (String, Mesh, HdrImage);

/// Each part's mesh and albedo, with what they say a user should know. Each part is
/// rasterised at its albedo's size, as relighting it would be: a mesh with no surface there
/// is refused as `relight` refuses it.
fn read(args: &AssetArgs) -> Result<(Vec<Part>, Vec<String>)> {
    let (mut read, mut warnings) = (Vec::new(), Vec::new());
    for (input, albedo) in parts(args) {
        let options = inputs::load_options(&input);
        let mesh = relume_raster::load(&args.mesh, &options)?;
        let image = inputs::texture(albedo, (&args.images, &options), 1.0, ClipLevel(None))?.image;
        let size = (image.width(), image.height());
        let raster = inputs::raster(&mesh, &args.mesh, &args.mesh_input, size, (0, Positions::Skip))?;
        warnings.extend(inputs::raster_warnings(&raster, &args.mesh_input));
        warnings.extend(inputs::albedo_warnings(&image, albedo));
        read.push((input.page_name(), mesh, image));
    }
    // The loader's warnings are the file's: the same for every page.
    if let Some((_, mesh, _)) = read.first() {
        warnings.extend(inputs::mesh_warnings(mesh, &args.mesh));
    }
    Ok((read, warnings))
}

/// What gathering needs at its peak: the mesh once per page, each albedo, the raster of the
/// largest, and every PNG with its 8-bit pixels.
fn estimate(args: &AssetArgs) -> memory::Estimate {
    let pages = parts(args);
    let inputs: memory::Cost =
        pages.iter().map(|(_, albedo)| memory::image(albedo) + memory::mesh(&args.mesh)).sum();
    let pixels: Vec<u64> = pages.iter().map(|(_, albedo)| memory::pixels(albedo)).collect();
    let largest = pixels.iter().copied().max().unwrap_or(0);
    let working = memory::RASTER_PER_TEXEL * largest + 6 * pixels.iter().sum::<u64>();
    let advice = "smaller diffuse maps would fit".to_string();
    memory::Estimate::new(inputs, working, format!("gathering {}", args.output.display()), advice)
}

/// `relume asset`
pub fn run(args: &AssetArgs) -> Result<()> {
    if !crate::outputs::is_glb(&args.output) {
        bail!("{}: the asset is binary glTF; name a .glb file", args.output.display());
    }
    let mut inputs: Vec<PathBuf> = vec![args.mesh.clone()];
    inputs.extend(parts(args).into_iter().map(|(_, albedo)| albedo.to_path_buf()));
    let outputs = Outputs::plan(&[(args.output.as_path(), Kind::Other)], &inputs)?;
    let estimate = estimate(args);
    estimate.check(args.resources.limit())?;
    let (read, warnings) = read(args)?;
    show_warnings(&warnings);
    let parts: Vec<(&str, &Mesh, &HdrImage)> = read.iter().map(|(n, m, a)| (n.as_str(), m, a)).collect();
    outputs.write_asset(&args.output, &parts)?;
    let triangles: usize = read.iter().map(|(_, m, _)| m.triangles.len()).sum();
    say!(
        "relume: {} of {triangles} triangles -> {}",
        crate::report::counted(read.len(), "page"),
        args.output.display()
    );
    outputs.commit()
}
