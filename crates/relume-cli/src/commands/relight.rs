//! `relume relight`: a diffuse map relit in texture space under a new probe.

use anyhow::{Result, bail};
use relume_probe::HdrImage;
use relume_probe::io::WriteOptions;
use relume_raster::{Atlas, Mesh, Positions, UvRaster};
use serde::Serialize;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

use crate::args::{MeshInput, RelightArgs};
use crate::inputs::{self, BadPixelPolicy, LoadedProbe, PageInput, ProbePixels};
use crate::lighting;
use crate::memory;
use crate::outputs::{Kind, Outputs};
use crate::preview;
use crate::report::{MethodReport, is_png, show_warnings};
use crate::stages::{Stages, Timings};
use crate::values::ClipLevel;
use crate::visibility::{self, InterreflectionReport, VisibilityReport};

/// The `--report` of `relume relight`.
#[derive(Serialize)]
struct RelightReport {
    mesh: String,
    albedo: String,
    probe: String,
    probe_pixels: ProbePixels,
    width: usize,
    height: usize,
    texels_covered: usize,
    #[serde(flatten)]
    method: MethodReport,
    /// The exposure of the PNG preview, in stops, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    preview_exposure: Option<f32>,
    /// The mesh's own shadows under the new probe, unless `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    visibility: Option<VisibilityReport>,
    /// The bounces of the mesh's own light, unless `--bounces 0` or `--visibility off`.
    #[serde(skip_serializing_if = "Option::is_none")]
    interreflection: Option<InterreflectionReport>,
    /// Each texture page, where there are several: relit at once in one atlas of `width` by
    /// `height` texels.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pages: Vec<PageReport>,
    memory: memory::MemoryReport,
    timings_ms: Timings,
    warnings: Vec<String>,
}

/// One texture page of the `--report` of `relume relight`.
#[derive(Serialize)]
struct PageReport {
    page: String,
    albedo: String,
    relit: String,
    width: usize,
    height: usize,
}

/// The file `path` names for `page`: itself for the one page of a run, else with `_PAGE`
/// after its stem.
fn page_file(path: &Path, pages: &[PageInput], page: &PageInput) -> PathBuf {
    match pages {
        [_] => path.to_path_buf(),
        _ => crate::outputs::page_path(path, &page.input.page_name()),
    }
}

/// Plans the relit texture and its preview, each per page, and the report.
fn plan(args: &RelightArgs, pages: &[PageInput]) -> Result<Outputs> {
    let images: Vec<PathBuf> = [Some(&args.output), args.png.as_ref()]
        .into_iter()
        .flatten()
        .flat_map(|path| pages.iter().map(|page| page_file(path, pages, page)))
        .collect();
    let mut planned: Vec<(&Path, Kind)> = images.iter().map(|p| (p.as_path(), Kind::Image)).collect();
    planned.extend(args.report.report.as_deref().map(|p| (p, Kind::Other)));
    let mut inputs = vec![args.mesh.clone()];
    inputs.extend(pages.iter().map(|p| p.path.clone()));
    inputs.extend(args.emission.iter().cloned());
    let l = &args.lighting;
    inputs.extend(inputs::probe_files(&l.probe, &l.probe_input)?);
    Outputs::plan(&planned, &inputs)
}

/// What relighting needs at its peak: the mesh, the decoded albedo, emission and probe, the
/// probe's sources, and per texel the raster and the relit texture.
fn memory_estimate(args: &RelightArgs, pages: &[PageInput]) -> Result<memory::Estimate> {
    let l = &args.lighting;
    let probe_files = inputs::probe_files(&l.probe, &l.probe_input)?;
    let image_files = pages.iter().map(|p| p.path.as_path()).chain(args.emission.as_deref());
    memory::refuse_oversized(
        image_files.chain(probe_files.iter().map(std::path::PathBuf::as_path)),
        args.images.max_pixels,
    )?;
    let probe = memory::probe(&probe_files);
    let albedos: Vec<memory::TextureSize> =
        pages.iter().map(|p| memory::TextureSize::of(&p.path, &inputs::load_options(&p.input))).collect();
    for albedo in &albedos {
        albedo.refuse_oversized(args.images.max_pixels)?;
    }
    let texels = memory::atlas_texels(&albedos, 2 * args.gutter.gutter.max(1) as u64);
    // Several pages are held beside their atlas, and each page's faces beside the atlas's.
    let mesh = memory::MeshSize::of(&args.mesh);
    let (albedo, mut meshes) = match albedos.as_slice() {
        [one] => (one.cost(), mesh.cost()),
        many => {
            let atlas = memory::Cost { reading: 0, held: memory::IMAGE_PER_PIXEL * texels };
            (
                many.iter().map(memory::TextureSize::cost).sum::<memory::Cost>() + atlas,
                mesh.cost() + mesh.cost(),
            )
        }
    };
    meshes = meshes
        + match args.visibility.visibility {
            crate::args::VisibilityArg::Off => mesh.rasterising(),
            _ => memory::traced_against(&mesh, pages),
        };
    let images = albedo + args.emission.as_deref().map(memory::image).unwrap_or_default();
    let inputs = meshes + probe + images;
    let shadows = match (args.visibility.visibility, args.bounces.bounces()) {
        (crate::args::VisibilityArg::Off, _) => 0,
        (_, relume_visibility::Bounces::Fixed(0)) => memory::VISIBILITY_PER_TEXEL,
        _ => memory::VISIBILITY_PER_TEXEL + memory::BOUNCES_PER_TEXEL,
    };
    let per_texel = memory::RASTER_PER_TEXEL + memory::RELIGHT_PER_TEXEL + shadows;
    let advice =
        memory::advice(args.resources.limit(), inputs, per_texel + memory::IMAGE_PER_PIXEL, |side| {
            format!("a texture of {side}x{side} or less would fit (resize --albedo)")
        });
    let named = match albedos.as_slice() {
        [one] => one.named(),
        _ => format!("{} pages of {}", albedos.len(), args.mesh.display()),
    };
    Ok(memory::Estimate::new(inputs, per_texel * texels, format!("relighting {named}"), advice))
}

/// Each page's relit texture: the one relit for one page, cut out of the atlas for several,
/// each texel where the page's faces cover it, on the page or in its margin.
fn page_textures<'a>(
    relit: &'a HdrImage,
    raster: &UvRaster,
    paged: Option<&Atlas>,
) -> Result<Vec<Cow<'a, HdrImage>>> {
    let Some(atlas) = paged else { return Ok(vec![Cow::Borrowed(relit)]) };
    let covered: Vec<bool> = (0..raster.width * raster.height).map(|i| raster.is_covered(i)).collect();
    (0..atlas.places.len()).map(|k| Ok(Cow::Owned(atlas.cut(relit, &covered, k)?))).collect()
}

/// The relit texture of each page and its preview, all at one exposure. A PNG output is a
/// preview too, with the preview's exposure and tone curve: radiance has no 8-bit encoding of
/// its own.
fn write(
    args: &RelightArgs,
    (pages, relit): (&[PageInput], &[Cow<HdrImage>]),
    exposure: f32,
    outputs: &Outputs,
) -> Result<()> {
    let preview = WriteOptions { exposure, tonemap: args.preview.tonemap().into(), ..Default::default() };
    let linear =
        WriteOptions { pixel_type: args.pixel_type.unwrap_or_default().into(), ..Default::default() };
    for (page, relit) in pages.iter().zip(relit) {
        let output = page_file(&args.output, pages, page);
        outputs.write_image(&output, relit, if is_png(&args.output) { &preview } else { &linear })?;
        if let Some(path) = &args.png {
            outputs.write_image(&page_file(path, pages, page), relit, &preview)?;
        }
    }
    Ok(())
}

/// Several pages' texels as one image, for the one exposure of all their previews.
fn all_texels(relit: &[Cow<HdrImage>]) -> Result<HdrImage> {
    let pixels: Vec<[f32; 3]> = relit.iter().flat_map(|r| r.pixels().iter().copied()).collect();
    Ok(HdrImage::new(pixels.len(), 1, pixels)?)
}

/// What `relume relight` reads.
struct Loaded {
    /// The faces relit: the mesh's, or every page's in the atlas.
    mesh: Mesh,
    /// The flags that read them, without any that pick a page where there are several.
    input: MeshInput,
    /// Their albedo: the page's, or every page's in the atlas.
    albedo: HdrImage,
    emission: Option<HdrImage>,
    probe: LoadedProbe,
    /// Where there are several pages, their atlas.
    atlas: Option<Atlas>,
    /// What the mesh's loader and each page's albedo say a user should know.
    warnings: Vec<String>,
}

/// The pages' faces and albedos, as one mesh and albedo: the one page's, or an atlas of all;
/// with what the loader and each albedo say (a page's faces say what the file says).
fn read_pages(
    args: &RelightArgs,
    pages: &[PageInput],
) -> Result<(Mesh, HdrImage, Option<Atlas>, Vec<String>)> {
    let (mut read, mut warnings) = (Vec::new(), Vec::new());
    for page in pages {
        let mesh = inputs::mesh(&args.mesh, &page.input)?;
        let picked = inputs::load_options(&page.input);
        let albedo = inputs::texture(&page.path, (&args.images, &picked), 1.0, ClipLevel(None))?.image;
        warnings.extend(inputs::albedo_warnings(&albedo, &page.path));
        read.push((mesh, albedo));
    }
    if let Some((mesh, _)) = read.first() {
        warnings.splice(0..0, inputs::mesh_warnings(mesh, &args.mesh));
    }
    if read.len() == 1 {
        let (mesh, albedo) = read.remove(0);
        return Ok((mesh, albedo, None, warnings));
    }
    let sized: Vec<inputs::AtlasPage> =
        pages.iter().zip(&read).map(|(p, (mesh, a))| (&p.input, mesh, (a.width(), a.height()))).collect();
    let mut atlas = inputs::atlas(&args.mesh, &args.mesh_input, &sized, 2 * args.gutter.gutter.max(1))?.map_err(|why| {
        anyhow::anyhow!(
            "{}: its pages are relit at once in one texture, and {why}; relight a page at a time with --material or --udim",
            args.mesh.display()
        )
    })?;
    let albedo = atlas.assemble(&read.iter().map(|(_, a)| a).collect::<Vec<_>>())?;
    let mesh = std::mem::take(&mut atlas.mesh);
    Ok((mesh, albedo, Some(atlas), warnings))
}

/// The pages, the optional emission and the probe.
fn load(args: &RelightArgs, pages: &[PageInput]) -> Result<Loaded> {
    let (mesh, albedo, atlas, warnings) = read_pages(args, pages)?;
    let input = match pages {
        [one] => one.input.clone(),
        _ => args.mesh_input.clone(),
    };
    let size = (albedo.width(), albedo.height());
    let emission = args
        .emission
        .as_ref()
        .map(|p| inputs::texture_of_size(p, &args.images, 1.0, size, "emission").map(|t| t.image))
        .transpose()?;
    let l = &args.lighting;
    let probe = inputs::probe(&l.probe, &l.probe_input, &args.images, BadPixelPolicy::Refuse)?;
    Ok(Loaded { mesh, input, albedo, emission, probe, atlas, warnings })
}

/// The typed flags that changed nothing: a method's settings it does not read, and the
/// output flags no output takes.
fn unused_flags(args: &RelightArgs) -> Vec<String> {
    let mut warnings: Vec<String> =
        crate::lighting::unused_settings(&args.lighting.method, &[]).into_iter().collect();
    warnings.extend(visibility::bounces_unused(args.visibility.visibility, &args.bounces));
    let images: Vec<&Path> =
        [Some(&args.output), args.png.as_ref()].into_iter().flatten().map(PathBuf::as_path).collect();
    warnings.extend(crate::outputs::unused_output_flags(&images, Some(&args.preview), args.pixel_type));
    warnings
}

/// The pages to relight: one per `--page`, or those of `--albedo` or a glTF's own base colour.
/// Several are refused with the emission, which is one texture's.
fn pages(args: &RelightArgs) -> Result<Vec<PageInput>> {
    if args.albedo.is_none()
        && args.page.is_empty()
        && inputs::mesh_format(&args.mesh) != Some(inputs::MeshFormat::Gltf)
    {
        bail!(
            "{}: give --albedo, the diffuse map to relight; only a glTF carries its own",
            args.mesh.display()
        );
    }
    let pages = inputs::pages(&args.mesh, &args.mesh_input, &args.page, Some(args.albedo()))?;
    if pages.len() > 1 && args.emission.is_some() {
        bail!(
            "{}: its {} pages are relit at once, and --emission is one texture's; relight a page at a time with --material",
            args.mesh.display(),
            pages.len()
        );
    }
    Ok(pages)
}

/// The shadows of the mesh under the new probe, unless `--visibility off`; an atlas of pages
/// gathers its bounces as densely as its widest page alone would.
fn own_shadows(
    args: &RelightArgs,
    loaded: &Loaded,
    raster: &UvRaster,
) -> Result<Option<visibility::Shadows>> {
    let (pass, tolerance) = (args.visibility.visibility, args.lighting.method.tolerance);
    let file = (args.mesh.as_path(), &loaded.input);
    let mut shadows = visibility::shadows(pass, &loaded.mesh, file, raster, &loaded.probe.probe, tolerance)?;
    if let (Some(s), Some(atlas)) = (&mut shadows, &loaded.atlas) {
        let widest = atlas.places.iter().map(|p| p.width).max().unwrap_or(atlas.width);
        s.gather_stride = relume_visibility::gather_stride(widest);
    }
    Ok(shadows)
}

/// The pages' sizes in words: "1024x1024 and 512x512".
fn sizes(atlas: &Atlas) -> String {
    let each: Vec<String> = atlas.places.iter().map(|p| format!("{}x{}", p.width, p.height)).collect();
    crate::report::and_list(&each)
}

/// Each page's report, where there are several.
fn page_reports(args: &RelightArgs, pages: &[PageInput], atlas: Option<&Atlas>) -> Vec<PageReport> {
    let Some(atlas) = atlas else { return Vec::new() };
    let report = |(page, place): (&PageInput, &relume_raster::Place)| PageReport {
        page: page.input.page_name(),
        albedo: page.path.display().to_string(),
        relit: page_file(&args.output, pages, page).display().to_string(),
        width: place.width,
        height: place.height,
    };
    pages.iter().zip(&atlas.places).map(report).collect()
}

/// `relume relight`
pub fn run(args: &RelightArgs) -> Result<()> {
    let pages = pages(args)?;
    let outputs = plan(args, &pages)?;
    let estimate = memory_estimate(args, &pages)?;
    estimate.check(args.resources.limit())?;
    let stages = Stages::new(6);
    let loaded = stages.run("load", "loading", || load(args, &pages))?;
    let size = (loaded.albedo.width(), loaded.albedo.height());
    let raster = stages.run("raster", "rasterising", || {
        inputs::raster(&loaded.mesh, &args.mesh, &loaded.input, size, (0, Positions::Keep))
    })?;
    let selection = stages.run("prefilter", "prefiltering", || {
        lighting::select_for_texels(&loaded.probe.probe, &args.lighting.method, &raster, &args.mesh)
    })?;
    let shadows =
        stages.run("visibility", "tracing the mesh's own shadows", || own_shadows(args, &loaded, &raster))?;
    let (relit, interreflection) = stages.run("relight", "relighting", || {
        let light = (selection.irradiance.as_ref(), shadows.as_ref());
        let textures = (&loaded.albedo, loaded.emission.as_ref());
        visibility::relit(
            (&loaded.mesh, &raster),
            textures,
            light,
            (args.bounces.bounces(), args.gutter.gutter),
        )
    })?;
    let relit = page_textures(&relit, &raster, loaded.atlas.as_ref())?;
    let exposure = match relit.as_slice() {
        [one] => preview::stops(args.preview.exposure(), one),
        many => preview::stops(args.preview.exposure(), &all_texels(many)?),
    };
    stages.run("write", "writing", || write(args, (&pages, &relit), exposure, &outputs))?;
    let mut warnings = inputs::probe_warnings(&loaded.probe);
    warnings.extend(unused_flags(args));
    warnings.extend(selection.warnings.iter().cloned());
    warnings.extend(inputs::raster_warnings(&raster, &loaded.input));
    warnings.extend(loaded.warnings.iter().cloned());
    warnings.extend(shadows.iter().flat_map(|s| visibility::warnings(&s.report, &loaded.input)));
    show_warnings(&warnings);
    if let Some(s) = &shadows {
        say!("relume: visibility: {}", s.report.verdict);
    }
    if let Some(r) = &interreflection {
        say!("relume: interreflection: {}", r.verdict);
    }
    let written: Vec<String> =
        pages.iter().map(|p| page_file(&args.output, &pages, p).display().to_string()).collect();
    let what = match &loaded.atlas {
        Some(atlas) => format!("{} pages ({})", pages.len(), sizes(atlas)),
        None => format!("{}x{}", size.0, size.1),
    };
    say!(
        "relume: relit {what} under {} with {} ({}) -> {}",
        args.lighting.probe.display(),
        selection.method.label(),
        crate::report::error_phrase(&selection),
        crate::report::and_list(&written)
    );
    let report = RelightReport {
        mesh: args.mesh.display().to_string(),
        albedo: pages.iter().map(|p| p.path.display().to_string()).collect::<Vec<_>>().join(", "),
        probe: args.lighting.probe.display().to_string(),
        probe_pixels: loaded.probe.pixels.clone(),
        width: size.0,
        height: size.1,
        texels_covered: raster.stats.texels_covered + raster.stats.texels_partial,
        method: MethodReport::new(&selection, args.lighting.method.tolerance),
        preview_exposure: (args.png.is_some() || is_png(&args.output)).then_some(exposure),
        visibility: shadows.map(|s| s.report),
        interreflection,
        pages: page_reports(args, &pages, loaded.atlas.as_ref()),
        memory: memory::MemoryReport::now(estimate.bytes, args.resources.limit()),
        timings_ms: stages.finish(),
        warnings,
    };
    if let Some(path) = &args.report.report {
        outputs.write_json(path, &report)?;
    }
    outputs.commit()
}
