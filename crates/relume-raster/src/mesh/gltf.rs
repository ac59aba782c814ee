//! glTF 2.0 (.gltf and .glb) through `gltf`: the default scene's nodes with their transforms.

use std::collections::HashSet;
use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::mesh::Mode;

use super::{BaseColor, LoadOptions, MaterialUse, Mesh};
use crate::{Error, ErrorKind};

pub(super) fn load(path: &Path, options: &LoadOptions) -> Result<Mesh, Error> {
    let what = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, &e))?;
    let gltf = parse(&bytes, &what)?;
    let buffers = gltf::import_buffers(&gltf.document, path.parent(), gltf.blob.clone())
        .map_err(|e| Error::invalid(&what, format!("glTF buffers: {e}")))?;
    let mut mesh = Mesh::default();
    let (mut all_normals, mut skipped) = (true, 0);
    let (mut transformed, mut coloured, mut unwrapped) = (0, 0, 0);
    for (prim, world) in picked_primitives(&gltf.document, options, &what)? {
        // Points and lines have no surface to texture: skipped, as an OBJ's are.
        if matches!(prim.mode(), Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip) {
            skipped += 1;
            continue;
        }
        let uv_transform = base_color_transform(&prim, options.uv_set);
        transformed += usize::from(uv_transform.is_some());
        coloured += usize::from(prim.get(&gltf::Semantic::Colors(0)).is_some());
        let first_uv = mesh.uvs.len();
        all_normals &= append_primitive(&mut mesh, (&prim, uv_transform), &buffers, world, options, &what)?;
        let outside = mesh.uvs[first_uv..]
            .iter()
            .any(|uv| !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y));
        unwrapped += usize::from(outside && !repeats(&prim));
    }
    if transformed > 0 {
        mesh.warnings.push(format!(
            "the base colour's KHR_texture_transform is applied to the UVs of {}, as a viewer maps the texture",
            primitives(transformed)
        ));
    }
    if unwrapped > 0 {
        mesh.warnings.push(format!(
            "the base-colour sampler of {} clamps or mirrors UVs outside [0, 1], where relume wraps them as a repeating texture does",
            primitives(unwrapped)
        ));
    }
    if coloured > 0 {
        mesh.warnings.push(format!(
            "the COLOR_0 vertex colours of {} are not read: glTF multiplies them into the base colour, which relume takes from its texture and factor alone",
            primitives(coloured)
        ));
    }
    if skipped > 0 {
        let primitives = primitives(skipped);
        if mesh.triangles.is_empty() {
            let detail = format!("no triangles, only {primitives} of points or lines");
            return Err(Error::not_supported(&what, detail));
        }
        mesh.warnings.push(format!("{primitives} of points or lines skipped: they have no surface"));
    }
    if let (Some(name), true) = (&options.material, mesh.triangles.is_empty()) {
        let of =
            options.object.as_ref().map_or(String::new(), |o| format!(" of the node or mesh named {o:?}"));
        return Err(Error::invalid(&what, format!("no triangles{of} use the material named {name:?}")));
    }
    if let (Some(name), true) = (&options.object, mesh.triangles.is_empty()) {
        return Err(Error::invalid(&what, format!("the node or mesh named {name:?} holds no triangles")));
    }
    if !all_normals {
        mesh.normals.clear();
    }
    mesh.normals_from_file = !mesh.normals.is_empty();
    Ok(mesh)
}

/// Whether `prim`'s base-colour texture repeats in both directions, as relume's wrapped UVs
/// read it (glTF's default); true without a texture.
fn repeats(prim: &gltf::Primitive) -> bool {
    let Some(info) = prim.material().pbr_metallic_roughness().base_color_texture() else { return true };
    let sampler = info.texture().sampler();
    [sampler.wrap_s(), sampler.wrap_t()].iter().all(|w| *w == gltf::texture::WrappingMode::Repeat)
}

/// `n` primitives in words: "1 primitive", "2 primitives".
fn primitives(n: usize) -> String {
    if n == 1 { "1 primitive".to_string() } else { format!("{n} primitives") }
}

/// The primitives of the default scene's nodes that `options.object` picks (all of them
/// without it), of the material `options.material` where it names one, each with its node's
/// world transform: what the mesh and its texture are read from.
fn picked_primitives<'a>(
    document: &'a gltf::Document,
    options: &LoadOptions,
    what: &str,
) -> Result<Vec<(gltf::Primitive<'a>, Mat4)>, Error> {
    let chosen = options.object.as_deref().map(|name| named_nodes(document, name, what)).transpose()?;
    let material = options.material.as_deref();
    if let Some(name) = material.filter(|m| !document.materials().any(|x| x.name() == Some(m))) {
        let names: Vec<&str> = document.materials().filter_map(|m| m.name()).collect();
        let found =
            if names.is_empty() { "the file names none".to_string() } else { format!("found {names:?}") };
        return Err(Error::invalid(what, format!("no material named {name:?} ({found})")));
    }
    let mut primitives = Vec::new();
    for (node, world) in world_nodes(document, what)? {
        if chosen.as_ref().is_some_and(|c| !c.contains(&node.index())) {
            continue;
        }
        let all = node.mesh().into_iter().flat_map(|m| m.primitives());
        let of_material = all.filter(|p| material.is_none_or(|m| p.material().name() == Some(m)));
        primitives.extend(of_material.map(|p| (p, world)));
    }
    Ok(primitives)
}

/// The indices of the nodes that `name` picks, as `--object` picks an OBJ's object: each node
/// named so, or whose mesh is, with every node below it (a named empty's children).
fn named_nodes(document: &gltf::Document, name: &str, what: &str) -> Result<HashSet<usize>, Error> {
    let picked = |n: &gltf::Node| n.name() == Some(name) || n.mesh().and_then(|m| m.name()) == Some(name);
    let mut stack: Vec<gltf::Node> = document.nodes().filter(picked).collect();
    let mut chosen = HashSet::new();
    while let Some(node) = stack.pop() {
        // A cyclic hierarchy visits a node once; world_nodes refuses it.
        if chosen.insert(node.index()) {
            stack.extend(node.children());
        }
    }
    if chosen.is_empty() {
        let mut names: Vec<&str> = document.nodes().filter_map(|n| n.name()).collect();
        names.extend(document.meshes().filter_map(|m| m.name()));
        names.sort_unstable();
        names.dedup();
        let found =
            if names.is_empty() { "the file names none".to_string() } else { format!("found {names:?}") };
        return Err(Error::invalid(what, format!("no node or mesh named {name:?} ({found})")));
    }
    Ok(chosen)
}

/// The file's document, checked. An extension it requires and the reader lacks, such as Draco
/// or meshopt compression, is named as what is not supported rather than as invalid glTF.
fn parse(bytes: &[u8], what: &str) -> Result<gltf::Gltf, Error> {
    check_glb_header(bytes, what)?;
    gltf::Gltf::from_slice(bytes).map_err(|e| {
        let unread: Vec<String> = gltf::Gltf::from_slice_without_validation(bytes)
            .map(|g| {
                let known = gltf::json::extensions::ENABLED_EXTENSIONS;
                g.document.extensions_required().filter(|x| !known.contains(x)).map(str::to_owned).collect()
            })
            .unwrap_or_default();
        if unread.is_empty() {
            return Error::invalid(what, format!("glTF: {e}"));
        }
        let detail =
            format!("it requires {}, which relume does not read; export it without", unread.join(", "));
        Error::not_supported(what, detail)
    })
}

/// gltf 1.4 subtracts the 12-byte header from a glb's stated length unchecked (found by
/// fuzzing): refuse such a header first.
fn check_glb_header(bytes: &[u8], what: &str) -> Result<(), Error> {
    if let Some(stated) = bytes.strip_prefix(b"glTF").and_then(|rest| rest.get(4..8)) {
        let stated = u32::from_le_bytes([stated[0], stated[1], stated[2], stated[3]]);
        if stated < 12 {
            return Err(Error::invalid(
                what,
                format!("glb header states a length of {stated} bytes, less than the header itself"),
            ));
        }
    }
    Ok(())
}

/// Every node of the default scene (or the first, or all nodes without a scene) with its world
/// transform, parents before children.
fn world_nodes<'a>(document: &'a gltf::Document, what: &str) -> Result<Vec<(gltf::Node<'a>, Mat4)>, Error> {
    let scene = document.default_scene().or_else(|| document.scenes().next());
    let roots: Vec<gltf::Node> = match scene {
        Some(s) => s.nodes().collect(),
        None => document.nodes().collect(),
    };
    let mut stack: Vec<(gltf::Node, Mat4)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY)).collect();
    let mut out = Vec::new();
    while let Some((node, parent)) = stack.pop() {
        if out.len() >= 1_000_000 {
            return Err(Error::invalid(what, "node hierarchy too deep or cyclic"));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for child in node.children() {
            stack.push((child, world));
        }
        out.push((node, world));
    }
    Ok(out)
}

/// One primitive's attributes, read and checked.
struct Attributes {
    positions: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    normals: Option<Vec<[f32; 3]>>,
    indices: Vec<u32>,
}

/// The UV sets `prim` does have, for the message about one it lacks.
fn uv_sets(prim: &gltf::Primitive) -> String {
    let sets: Vec<String> = prim
        .attributes()
        .filter_map(|(semantic, _)| match semantic {
            gltf::Semantic::TexCoords(n) => Some(format!("TEXCOORD_{n}")),
            _ => None,
        })
        .collect();
    if sets.is_empty() {
        return ": no texture coordinates at all, and relume needs UVs".into();
    }
    format!(" (it has {})", sets.join(", "))
}

fn read_attributes(
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    uv_set: u32,
    what: &str,
) -> Result<Attributes, Error> {
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));
    // The reader gives nothing both for a missing attribute and for one whose accessor does not
    // fit its buffer; tell the two apart.
    let missing = |semantic: gltf::Semantic, name: &str| {
        if prim.get(&semantic).is_some() {
            Error::invalid(
                what,
                format!("the {name} accessor lies outside its buffer (bad offset or length)"),
            )
        } else if let gltf::Semantic::TexCoords(_) = semantic {
            Error::new(what, ErrorKind::NoUvs, format!("a primitive has no {name}{}", uv_sets(prim)))
        } else {
            Error::invalid(what, format!("a primitive has no {name}: relume needs it"))
        }
    };
    let positions: Vec<[f32; 3]> =
        reader.read_positions().ok_or_else(|| missing(gltf::Semantic::Positions, "POSITION"))?.collect();
    let uv_name = format!("TEXCOORD_{uv_set}");
    let uvs: Vec<[f32; 2]> = reader
        .read_tex_coords(uv_set)
        .ok_or_else(|| missing(gltf::Semantic::TexCoords(uv_set), &uv_name))?
        .into_f32()
        .collect();
    let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|n| n.collect());
    let n = positions.len();
    if uvs.len() != n || normals.as_ref().is_some_and(|v| v.len() != n) {
        return Err(Error::invalid(what, "attribute counts differ within a primitive"));
    }
    let indices: Vec<u32> = match reader.read_indices() {
        Some(i) => i.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    let indices = triangle_list(prim.mode(), indices);
    Ok(Attributes { positions, uvs, normals, indices })
}

/// A primitive's indices as a list of triangles, each counter-clockwise as its mode winds it
/// (glTF 2.0, 3.7.2.1): a strip's triangle i is (i, i + 1 + i % 2, i + 2 − i % 2), so that
/// every other one is flipped back; a fan's is (i + 1, i + 2, 0).
fn triangle_list(mode: Mode, indices: Vec<u32>) -> Vec<u32> {
    let count = indices.len().saturating_sub(2);
    match mode {
        Mode::TriangleStrip => {
            (0..count).flat_map(|i| [i, i + 1 + i % 2, i + 2 - i % 2].map(|k| indices[k])).collect()
        }
        Mode::TriangleFan => (0..count).flat_map(|i| [indices[i + 1], indices[i + 2], indices[0]]).collect(),
        _ => indices,
    }
}

/// The base-colour texture's UV set: the texture transform's own where it names one
/// (KHR_texture_transform's `texCoord` overrides the texture info's).
fn base_color_set(info: &gltf::texture::Info) -> u32 {
    info.texture_transform().and_then(|t| t.tex_coord()).unwrap_or(info.tex_coord())
}

/// The KHR_texture_transform of `prim`'s base-colour texture, where it maps UV set `uv_set`:
/// uv' = offset + R(rotation) · (scale ⊙ uv), R turning counter-clockwise in UV space
/// ([[cos, sin], [−sin, cos]], the extension's matrix). `None` for an identity.
fn base_color_transform(prim: &gltf::Primitive, uv_set: u32) -> Option<glam::Affine2> {
    let info = prim.material().pbr_metallic_roughness().base_color_texture()?;
    let t = info.texture_transform().filter(|_| base_color_set(&info) == uv_set)?;
    let (sin, cos) = t.rotation().sin_cos();
    let turn = glam::Mat2::from_cols(Vec2::new(cos, -sin), Vec2::new(sin, cos));
    let matrix = turn * glam::Mat2::from_diagonal(Vec2::from(t.scale()));
    let affine = glam::Affine2::from_mat2_translation(matrix, Vec2::from(t.offset()));
    (affine != glam::Affine2::IDENTITY).then_some(affine)
}

/// Appends one primitive, transformed to the world, its UVs by `uv_transform`, to `mesh`;
/// returns whether it had normals.
fn append_primitive(
    mesh: &mut Mesh,
    (prim, uv_transform): (&gltf::Primitive, Option<glam::Affine2>),
    buffers: &[gltf::buffer::Data],
    world: Mat4,
    options: &LoadOptions,
    what: &str,
) -> Result<bool, Error> {
    let a = read_attributes(prim, buffers, options.uv_set, what)?;
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    // A mirroring transform reverses the winding (glTF 2.0, 3.7.4): swap two corners so that
    // normals computed from the triangles still face out of the front.
    let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
    let n = a.positions.len();
    let base = mesh.positions.len();
    for i in 0..n {
        mesh.positions.push(world.transform_point3(Vec3::from(a.positions[i])));
        // glTF puts UV (0, 0) at the top-left, as relume does.
        let uv = Vec2::from(a.uvs[i]);
        mesh.uvs.push(uv_transform.map_or(uv, |t| t.transform_point2(uv)));
        if let Some(ns) = &a.normals {
            mesh.normals.push((normal_matrix * Vec3::from(ns[i])).normalize_or_zero());
        }
    }
    for t in a.indices.chunks(3) {
        if t.len() < 3 {
            continue;
        }
        if t.iter().any(|&i| i as usize >= n) {
            return Err(Error::invalid(
                what,
                format!("index {:?} is out of range (primitive has {n} vertices)", [t[0], t[1], t[2]]),
            ));
        }
        let corners = if mirrored { [t[0], t[2], t[1]] } else { [t[0], t[1], t[2]] };
        mesh.triangles.push(corners.map(|i| (i as usize + base) as u32));
    }
    Ok(a.normals.is_some())
}

/// The one base-colour texture of the `picked` primitives, if any has one.
fn base_color_info<'a>(
    picked: &[gltf::Primitive<'a>],
    what: &str,
) -> Result<Option<gltf::texture::Info<'a>>, Error> {
    let mut used: Vec<gltf::texture::Info> = Vec::new();
    let image = |i: &gltf::texture::Info| i.texture().source().index();
    for prim in picked {
        let Some(info) = prim.material().pbr_metallic_roughness().base_color_texture() else { continue };
        if !used.iter().any(|u| image(u) == image(&info)) {
            used.push(info);
        }
    }
    if used.len() > 1 {
        used.sort_by_key(image);
        let names: Vec<String> = used.iter().map(|i| image_name(&i.texture().source())).collect();
        let detail = format!(
            "its primitives use {} base-colour images ({}), and relume reads one texture per mesh",
            names.len(),
            names.join(", ")
        );
        return Err(Error::new(what, ErrorKind::SeveralTextures, detail));
    }
    Ok(used.pop())
}

/// The bytes and MIME type of a `data:` URI's `MIME;base64,DATA` (RFC 2397), as glTF's
/// "glTF-Embedded" files carry their images.
fn data_uri(data: &str, what: &str) -> Result<(Vec<u8>, String), Error> {
    let Some((mime, encoded)) = data.split_once(";base64,") else {
        return Err(Error::not_supported(what, "a base-colour image in a data: URI that is not base64"));
    };
    let bytes = base64::decode(encoded)
        .map_err(|e| Error::invalid(what, format!("the base-colour image's data: URI: {e}")))?;
    Ok((bytes, mime.to_string()))
}

/// An image as a reader would know it: its name, its file, or its index.
fn image_name(image: &gltf::Image) -> String {
    match (image.name(), image.source()) {
        (Some(name), _) => format!("{name:?}"),
        (None, gltf::image::Source::Uri { uri, .. }) if !uri.starts_with("data:") => uri.to_string(),
        _ => format!("image {}", image.index()),
    }
}

/// The base colour of the primitives `options` picks (every node, or `--object`'s): the bytes
/// of its texture's image file and its MIME type, what a photogrammetry export carries as the
/// captured texture, and the factor that tints it. Refused when they use more than one image
/// or factor, or map the image by another UV set than the one rasterised: either would read
/// texels of one image through UVs laid out for another.
pub fn base_color(path: &Path, options: &LoadOptions) -> Result<BaseColor, Error> {
    let what = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, &e))?;
    let gltf = parse(&bytes, &what)?;
    let picked: Vec<gltf::Primitive> =
        picked_primitives(&gltf.document, options, &what)?.into_iter().map(|(p, _)| p).collect();
    let texture = base_color_info(&picked, &what)?;
    let factor = base_color_factor(&picked, texture.as_ref(), &what)?;
    let image = texture.map(|t| texture_image(&gltf, &t, (path, options), &what)).transpose()?;
    Ok(BaseColor { image, factor })
}

/// The triangles of every primitive of the default scene's nodes, from its accessors' counts,
/// without reading a buffer: a list's indices (or vertices) over 3, a strip's or fan's less 2.
pub fn triangle_count(path: &Path) -> Result<u64, Error> {
    let what = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, &e))?;
    let gltf = parse(&bytes, &what)?;
    let mut triangles = 0u64;
    for (node, _) in world_nodes(&gltf.document, &what)? {
        for prim in node.mesh().iter().flat_map(|m| m.primitives()) {
            let corners =
                prim.indices().or_else(|| prim.get(&gltf::Semantic::Positions)).map_or(0, |a| a.count());
            triangles += match prim.mode() {
                Mode::Triangles => corners as u64 / 3,
                Mode::TriangleStrip | Mode::TriangleFan => (corners as u64).saturating_sub(2),
                _ => 0,
            };
        }
    }
    Ok(triangles)
}

/// The materials of the primitives `options` picks, each once, in the order they are first
/// used (the default material, which a primitive without one takes, has no name).
pub fn materials(path: &Path, options: &LoadOptions) -> Result<Vec<MaterialUse>, Error> {
    let what = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, &e))?;
    let gltf = parse(&bytes, &what)?;
    let mut used: Vec<(Option<usize>, MaterialUse)> = Vec::new();
    for (prim, _) in picked_primitives(&gltf.document, options, &what)? {
        let material = prim.material();
        if used.iter().all(|(index, _)| *index != material.index()) {
            let textured = material.pbr_metallic_roughness().base_color_texture().is_some();
            used.push((
                material.index(),
                MaterialUse { name: material.name().map(str::to_string), textured },
            ));
        }
    }
    Ok(used.into_iter().map(|(_, material)| material).collect())
}

/// The image file of the base-colour texture `texture`, as bytes and a MIME type.
fn texture_image(
    gltf: &gltf::Gltf,
    texture: &gltf::texture::Info,
    (path, options): (&Path, &LoadOptions),
    what: &str,
) -> Result<(Vec<u8>, String), Error> {
    if base_color_set(texture) != options.uv_set {
        return Err(Error::invalid(
            what,
            format!(
                "its base-colour texture is mapped by TEXCOORD_{}, but UV set {} is rasterised",
                base_color_set(texture),
                options.uv_set
            ),
        ));
    }
    let image = texture.texture().source();
    match image.source() {
        gltf::image::Source::View { view, mime_type } => {
            let buffers = gltf::import_buffers(&gltf.document, path.parent(), gltf.blob.clone())
                .map_err(|e| Error::invalid(what, format!("glTF buffers: {e}")))?;
            let data = buffers.get(view.buffer().index()).map(|d| d.0.as_slice()).unwrap_or(&[]);
            let bytes = data.get(view.offset()..view.offset() + view.length()).ok_or_else(|| {
                Error::invalid(what, "the base-colour image's buffer view lies outside its buffer")
            })?;
            Ok((bytes.to_vec(), mime_type.to_string()))
        }
        gltf::image::Source::Uri { uri, mime_type } => match uri.strip_prefix("data:") {
            Some(data) => data_uri(data, what),
            None => {
                let file = path.parent().unwrap_or(Path::new(".")).join(uri);
                let bytes = std::fs::read(&file).map_err(|e| Error::io(&file, &e))?;
                Ok((bytes, mime_type.unwrap_or("").to_string()))
            }
        },
    }
}

/// The factor that tints the base colour of the picked primitives that use `texture`'s image,
/// or of all of them where none has a texture; 1 where none states one. Refused when they
/// differ, as two images are: relume reads one base colour per mesh.
fn base_color_factor(
    picked: &[gltf::Primitive],
    texture: Option<&gltf::texture::Info>,
    what: &str,
) -> Result<[f32; 3], Error> {
    let image = texture.map(|t| t.texture().source().index());
    let mut factors: Vec<[f32; 3]> = Vec::new();
    for prim in picked {
        let pbr = prim.material().pbr_metallic_roughness();
        if pbr.base_color_texture().map(|i| i.texture().source().index()) != image {
            continue;
        }
        let [r, g, b, _alpha] = pbr.base_color_factor();
        if !factors.contains(&[r, g, b]) {
            factors.push([r, g, b]);
        }
    }
    match factors.as_slice() {
        [] => Ok([1.0; 3]),
        [one] => Ok(*one),
        many => {
            let named: Vec<String> = many.iter().map(|[r, g, b]| format!("({r}, {g}, {b})")).collect();
            let detail = format!(
                "its primitives tint their base colour by {} factors ({}), and relume reads one base colour per mesh",
                many.len(),
                named.join(", ")
            );
            Err(Error::new(what, ErrorKind::SeveralTextures, detail))
        }
    }
}
