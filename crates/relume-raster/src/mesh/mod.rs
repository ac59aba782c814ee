//! Meshes from OBJ and glTF, in one convention: single-indexed triangles with per-vertex
//! position, normal and UV, where UV (0, 0) is the top-left corner of the texture.

#[cfg(feature = "gltf")]
mod glb;
#[cfg(feature = "gltf")]
mod gltf;
#[cfg(feature = "obj")]
mod obj;
mod udim;

use std::collections::HashMap;
use std::path::Path;

use glam::{Vec2, Vec3};

use crate::{Error, ErrorKind};

#[cfg(feature = "gltf")]
pub use glb::{AssetPart, encode_glb};
pub use udim::{FIRST_TILE, LAST_TILE, UdimLayout, udim_layout};

/// A triangle mesh with one index per corner.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// World-space positions.
    pub positions: Vec<Vec3>,
    /// Unit normals, one per vertex.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, (0, 0) at the top-left of the image, v downward.
    pub uvs: Vec<Vec2>,
    /// Corner indices.
    pub triangles: Vec<[u32; 3]>,
    /// Whether `normals` came from the file (else they were computed).
    pub normals_from_file: bool,
    /// Things the loader noticed and the caller should show.
    pub warnings: Vec<String>,
    /// Where the faces' materials name more than one diffuse texture (an OBJ's `map_Kd`s, as a
    /// photogrammetry export writes one per texture page), each material with its texture: one
    /// texture read for all the faces puts those of the other materials on texels laid out for
    /// another image. Empty otherwise.
    pub texture_pages: Vec<(String, String)>,
}

/// Where the normals come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NormalSource {
    /// The file's normals when present, otherwise smooth ones.
    #[default]
    Auto,
    /// The file's normals; an error when it has none.
    File,
    /// Angle-weighted vertex normals, shared across UV seams.
    Smooth,
    /// Each triangle's geometric normal.
    Flat,
}

/// Loading options.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    /// Only the object or group with this name (OBJ), or the node or mesh with it and the nodes
    /// below (glTF).
    pub object: Option<String>,
    /// Only the faces of the material with this name: an OBJ's `usemtl`, a glTF material's
    /// `name`.
    pub material: Option<String>,
    /// Only the faces in this UDIM tile (1001 to 1999), their UVs moved into [0, 1].
    pub udim: Option<u32>,
    /// glTF: use TEXCOORD_n. An OBJ has only set 0, and any other is refused.
    pub uv_set: u32,
    /// Normal source.
    pub normals: NormalSource,
    /// Refuse meshes with more triangles than this.
    pub max_triangles: usize,
}

/// Default triangle limit.
pub const DEFAULT_MAX_TRIANGLES: usize = 50_000_000;

/// Loads an OBJ, .gltf or .glb mesh, chosen by extension.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Mesh, Error> {
    let what = path.display().to_string();
    if path.is_dir() {
        return Err(Error::invalid(what, "is a directory, not a mesh file"));
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let mut mesh = match ext.as_str() {
        "obj" => load_obj(path, options)?,
        "gltf" | "glb" => load_gltf(path, options)?,
        _ => {
            return Err(Error::not_supported(what, format!("mesh format {ext:?} (use .obj, .gltf or .glb)")));
        }
    };
    if let Some(tile) = options.udim {
        if let Some(i) = mesh.uvs.iter().position(|p| !p.is_finite()) {
            return Err(Error::invalid(what, format!("texture coordinate {i} is not finite")));
        }
        udim::keep_tile(&mut mesh, tile, &what)?;
    }
    let max = if options.max_triangles == 0 { DEFAULT_MAX_TRIANGLES } else { options.max_triangles };
    let smoothed = match options.normals {
        NormalSource::Smooth => true,
        NormalSource::Auto => !mesh.normals_from_file,
        NormalSource::File | NormalSource::Flat => false,
    };
    finish(&mut mesh, &what, options.normals, max)?;
    if smoothed && (options.object.is_some() || options.material.is_some() || options.udim.is_some()) {
        smooth_as_whole(&mut mesh, path, options);
    }
    Ok(mesh)
}

/// Gives a part's vertices the smooth normals of the whole mesh at their positions, as the
/// whole read gives them: a surface cut into parts (texture pages, objects) stays smooth across
/// the cut instead of bending at each part's border. Where the whole cannot be read, the part
/// keeps its own and says why.
fn smooth_as_whole(part: &mut Mesh, path: &Path, options: &LoadOptions) {
    let options = LoadOptions { object: None, material: None, udim: None, ..options.clone() };
    let whole = match load(path, &options) {
        Ok(whole) => whole,
        Err(e) => {
            let why = e.to_string();
            part.warnings.push(format!(
                "the part's smooth normals bend at its border: the whole mesh could not be read to smooth across it ({why})"
            ));
            return;
        }
    };
    let at: HashMap<[u32; 3], Vec3> = whole
        .positions
        .iter()
        .zip(&whole.normals)
        .map(|(p, n)| (p.to_array().map(f32::to_bits), *n))
        .collect();
    for (p, n) in part.positions.iter().zip(&mut part.normals) {
        if let Some(whole_n) = at.get(&p.to_array().map(f32::to_bits)) {
            *n = *whole_n;
        }
    }
}

/// The error for a mesh format this build leaves out.
#[allow(dead_code)]
fn without(path: &Path, feature: &str) -> Error {
    Error::not_supported(
        path.display().to_string(),
        format!("relume-raster was built without its `{feature}` feature"),
    )
}

#[cfg(not(feature = "obj"))]
fn load_obj(path: &Path, _: &LoadOptions) -> Result<Mesh, Error> {
    Err(without(path, "obj"))
}

#[cfg(not(feature = "gltf"))]
fn load_gltf(path: &Path, _: &LoadOptions) -> Result<Mesh, Error> {
    Err(without(path, "gltf"))
}

#[cfg(feature = "obj")]
fn load_obj(path: &Path, options: &LoadOptions) -> Result<Mesh, Error> {
    obj::load(path, options)
}

#[cfg(feature = "gltf")]
fn load_gltf(path: &Path, options: &LoadOptions) -> Result<Mesh, Error> {
    gltf::load(path, options)
}

/// The triangles a mesh file holds, of every object, node and material, counted without
/// reading the mesh: what its cost in memory scales with, before it is read. An OBJ's faces
/// are counted a line at a time (a polygon of n corners is n − 2 triangles), a glTF's
/// primitives from their accessors' counts in the default scene, each node's own.
pub fn triangle_count(path: &Path) -> Result<u64, Error> {
    let what = path.display().to_string();
    if path.is_dir() {
        return Err(Error::invalid(what, "is a directory, not a mesh file"));
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match ext.as_str() {
        "obj" => count_obj(path),
        "gltf" | "glb" => count_gltf(path),
        _ => Err(Error::not_supported(what, format!("mesh format {ext:?} (use .obj, .gltf or .glb)"))),
    }
}

#[cfg(feature = "obj")]
fn count_obj(path: &Path) -> Result<u64, Error> {
    obj::triangle_count(path)
}

#[cfg(not(feature = "obj"))]
fn count_obj(path: &Path) -> Result<u64, Error> {
    Err(without(path, "obj"))
}

#[cfg(feature = "gltf")]
fn count_gltf(path: &Path) -> Result<u64, Error> {
    gltf::triangle_count(path)
}

#[cfg(not(feature = "gltf"))]
fn count_gltf(path: &Path) -> Result<u64, Error> {
    Err(without(path, "gltf"))
}

/// A glTF material's base colour, which glTF 2.0 (3.9.2) defines as the texture's linear
/// values times the factor: the diffuse albedo of a dielectric.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseColor {
    /// The base-colour texture as the bytes of its image file and its MIME type; `None` where
    /// the material has a factor alone.
    pub image: Option<(Vec<u8>, String)>,
    /// `baseColorFactor`'s red, green and blue (its alpha is coverage, not colour).
    pub factor: [f32; 3],
}

/// The base colour of the primitives `options` picks (its `object` and `uv_set`) from a .gltf
/// or .glb file, its image embedded or referenced; `None` when the path is not glTF. An error
/// when the primitives use more than one image or factor, or map the image by another UV set.
#[cfg(feature = "gltf")]
pub fn base_color(path: &Path, options: &LoadOptions) -> Result<Option<BaseColor>, Error> {
    if !is_gltf(path) {
        return Ok(None);
    }
    gltf::base_color(path, options).map(Some)
}

/// Without the `gltf` feature no file has a base colour this crate can find.
#[cfg(not(feature = "gltf"))]
pub fn base_color(_path: &Path, _options: &LoadOptions) -> Result<Option<BaseColor>, Error> {
    Ok(None)
}

/// A material a glTF's primitives use: its name, and whether its base colour has a texture.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialUse {
    /// The material's `name`, which glTF does not require.
    pub name: Option<String>,
    /// Whether it has a `baseColorTexture`.
    pub textured: bool,
}

/// The materials of the primitives `options` picks from a .gltf or .glb file, each once, in
/// the order first used: an export with a texture page per material lists its pages. Empty
/// when the path is not glTF.
#[cfg(feature = "gltf")]
pub fn gltf_materials(path: &Path, options: &LoadOptions) -> Result<Vec<MaterialUse>, Error> {
    if !is_gltf(path) {
        return Ok(Vec::new());
    }
    gltf::materials(path, options)
}

/// Without the `gltf` feature no file has materials this crate can list.
#[cfg(not(feature = "gltf"))]
pub fn gltf_materials(_path: &Path, _options: &LoadOptions) -> Result<Vec<MaterialUse>, Error> {
    Ok(Vec::new())
}

/// Whether `path` names a .gltf or .glb file.
#[cfg(feature = "gltf")]
fn is_gltf(path: &Path) -> bool {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    matches!(ext.as_str(), "gltf" | "glb")
}

/// The farthest a vertex may lie from the origin on any axis: an edge's squared length and
/// the products of two edges' coordinates overflow `f32` past about 9e18.
const MAX_COORDINATE: f32 = 1e18;

/// The unit normal of the triangle `p`, counter-clockwise; `None` when it has no area. In
/// double precision, as the cross product's squared length leaves `f32` once edges pass
/// about 4e9 (and falls under it below about 3e-12).
pub(crate) fn face_normal(p: [Vec3; 3]) -> Option<Vec3> {
    let (a, b) = ((p[1] - p[0]).as_dvec3(), (p[2] - p[0]).as_dvec3());
    a.cross(b).try_normalize().map(|n| n.as_vec3())
}

/// What a position outside [`within_reach`] is, for the error.
const UNREACHABLE: &str = "is not finite, or lies beyond ±1e18 where products of coordinates overflow";

/// Whether a position is finite and within [`MAX_COORDINATE`] on every axis.
fn within_reach(p: Vec3) -> bool {
    p.is_finite() && p.abs().max_element() <= MAX_COORDINATE
}

/// Validates a loaded mesh and settles its normals.
fn finish(mesh: &mut Mesh, what: &str, source: NormalSource, max_triangles: usize) -> Result<(), Error> {
    if mesh.triangles.is_empty() {
        return Err(Error::invalid(what, "the mesh has no faces"));
    }
    if mesh.triangles.len() > max_triangles {
        return Err(Error::invalid(
            what,
            format!("{} triangles is more than the limit of {max_triangles}", mesh.triangles.len()),
        ));
    }
    if let Some(i) = mesh.positions.iter().position(|&p| !within_reach(p)) {
        return Err(Error::invalid(what, format!("vertex {i} {UNREACHABLE}: {}", mesh.positions[i])));
    }
    if let Some(i) = mesh.uvs.iter().position(|p| !p.is_finite()) {
        return Err(Error::invalid(what, format!("texture coordinate {i} is not finite")));
    }
    let use_file = match source {
        NormalSource::Auto => mesh.normals_from_file,
        NormalSource::File if !mesh.normals_from_file => {
            return Err(Error::new(
                what,
                ErrorKind::NoNormals,
                "the file's normals were asked for, and it has none",
            ));
        }
        NormalSource::File => true,
        NormalSource::Smooth | NormalSource::Flat => false,
    };
    if use_file {
        if mesh.normals.iter().any(|n| !n.is_finite()) {
            return Err(Error::invalid(what, "the file's normals contain NaN or Inf"));
        }
        for n in &mut mesh.normals {
            *n = n.normalize_or_zero();
        }
    } else if source == NormalSource::Flat {
        // Give every corner its own vertex, carrying the face normal.
        let (mut p, mut uv, mut n, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for tri in &mesh.triangles {
            let q = tri.map(|i| mesh.positions[i as usize]);
            let face = face_normal(q).unwrap_or(Vec3::ZERO);
            let base = p.len() as u32;
            for &i in tri {
                p.push(mesh.positions[i as usize]);
                uv.push(mesh.uvs[i as usize]);
                n.push(face);
            }
            t.push([base, base + 1, base + 2]);
        }
        (mesh.positions, mesh.uvs, mesh.normals, mesh.triangles) = (p, uv, n, t);
        mesh.normals_from_file = false;
    } else {
        mesh.normals = smooth_normals(&mesh.positions, &mesh.triangles);
        mesh.normals_from_file = false;
    }
    Ok(())
}

impl Mesh {
    /// Checks that the attribute arrays agree in length and every index is in range, so that
    /// a mesh built by hand fails with an error rather than a panic.
    pub fn validate(&self) -> Result<(), Error> {
        let n = self.positions.len();
        if self.normals.len() != n || self.uvs.len() != n {
            return Err(Error::invalid(
                "mesh",
                format!(
                    "{n} positions but {} normals and {} UVs: one of each per vertex",
                    self.normals.len(),
                    self.uvs.len()
                ),
            ));
        }
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(Error::invalid("mesh", format!("triangle {t:?} indexes past {n} vertices")));
        }
        let finite = |i: usize| {
            within_reach(self.positions[i]) && self.normals[i].is_finite() && self.uvs[i].is_finite()
        };
        if let Some(i) = (0..n).find(|&i| !finite(i)) {
            let (p, t) = (self.positions[i], self.uvs[i]);
            return Err(Error::invalid("mesh", format!("vertex {i} {UNREACHABLE}: position {p}, UV {t}")));
        }
        Ok(())
    }
}

/// Angle-weighted vertex normals (Thürmer and Wüthrich), accumulated per distinct position so
/// that vertices split at UV seams share one normal.
pub fn smooth_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut group: HashMap<[u32; 3], usize> = HashMap::new();
    let ids: Vec<usize> = positions
        .iter()
        .map(|p| {
            let key = p.to_array().map(f32::to_bits);
            let next = group.len();
            *group.entry(key).or_insert(next)
        })
        .collect();
    let mut acc = vec![Vec3::ZERO; group.len()];
    for t in triangles {
        let p = t.map(|i| positions[i as usize]);
        let Some(n) = face_normal(p) else { continue };
        for k in 0..3 {
            // In double precision, for the reason face_normal is: the edges' squared lengths.
            let (a, b) = ((p[(k + 1) % 3] - p[k]).as_dvec3(), (p[(k + 2) % 3] - p[k]).as_dvec3());
            let angle = a.angle_between(b) as f32;
            if angle.is_finite() {
                acc[ids[t[k] as usize]] += n * angle;
            }
        }
    }
    ids.iter().map(|&g| acc[g].normalize_or_zero()).collect()
}

/// A unit UV sphere centred on the origin with analytic normals: u follows longitude from +X
/// toward +Z, v colatitude from +Y (v = 0 at the top of the texture). The seam's two copies of
/// each vertex have identical positions, and the poles are exact, so smoothing welds them.
pub fn uv_sphere(stacks: usize, slices: usize) -> Mesh {
    let (stacks, slices) = (stacks.max(2), slices.max(3));
    let mut m = Mesh::default();
    for i in 0..=stacks {
        for j in 0..=slices {
            let (u, v) = (j as f32 / slices as f32, i as f32 / stacks as f32);
            let theta = std::f32::consts::PI * v;
            // φ = 2π repeats φ = 0 exactly, and f32's sin(π) is not 0.
            let phi = if j == slices { 0.0 } else { std::f32::consts::TAU * u };
            let st = if i == 0 || i == stacks { 0.0 } else { theta.sin() };
            let p = Vec3::new(st * phi.cos(), theta.cos(), st * phi.sin());
            m.positions.push(p);
            m.normals.push(p.normalize_or_zero());
            m.uvs.push(Vec2::new(u, v));
        }
    }
    let row = (slices + 1) as u32;
    for i in 0..stacks as u32 {
        for j in 0..slices as u32 {
            let (a, b, c, d) = (i * row + j, i * row + j + 1, (i + 1) * row + j + 1, (i + 1) * row + j);
            m.triangles.push([a, b, c]);
            m.triangles.push([a, c, d]);
        }
    }
    m
}
