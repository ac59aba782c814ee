//! Meshes from OBJ and glTF, in one convention: single-indexed triangles with per-vertex
//! position, normal and UV, where UV (0, 0) is the top-left corner of the texture.

use std::collections::HashMap;
use std::path::Path;

#[cfg(feature = "gltf")]
use glam::{Mat3, Mat4};
use glam::{Vec2, Vec3};

use crate::Error;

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
    /// OBJ: only the object or group with this name.
    pub object: Option<String>,
    /// glTF: use TEXCOORD_n.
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
        return Err(Error::Invalid(what, "is a directory, not a mesh file".into()));
    }
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let mut mesh = match ext.as_str() {
        "obj" => load_obj(path, options)?,
        "gltf" | "glb" => load_gltf(path, options)?,
        _ => return Err(Error::NotSupported(what, format!("mesh format {ext:?} (use .obj, .gltf or .glb)"))),
    };
    let max = if options.max_triangles == 0 { DEFAULT_MAX_TRIANGLES } else { options.max_triangles };
    finish(&mut mesh, &what, options.normals, max)?;
    Ok(mesh)
}

/// The error for a mesh format this build leaves out.
#[allow(dead_code)]
fn without(path: &Path, feature: &str) -> Error {
    Error::NotSupported(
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
    let what = path.display().to_string();
    // tobj reads the whole file; make sure it is one and readable first.
    std::fs::metadata(path).map_err(|e| Error::Io(what.clone(), e))?;
    let load = tobj::LoadOptions { single_index: true, triangulate: true, ..Default::default() };
    let (models, _materials) =
        tobj::load_obj(path, &load).map_err(|e| Error::Invalid(what.clone(), format!("OBJ: {e}")))?;
    let mut mesh = Mesh::default();
    let mut any_normals = true;
    let mut picked = 0;
    for model in &models {
        if options.object.as_ref().is_some_and(|name| name != &model.name) {
            continue;
        }
        picked += 1;
        let m = &model.mesh;
        let base = mesh.positions.len() as u64;
        let n = m.positions.len() / 3;
        if m.texcoords.len() / 2 != n {
            return Err(Error::Invalid(
                what,
                format!("object {:?} has no texture coordinates (vt): relume needs UVs", model.name),
            ));
        }
        any_normals &= m.normals.len() / 3 == n;
        for i in 0..n {
            mesh.positions.push(Vec3::from_slice(&m.positions[3 * i..3 * i + 3]));
            // OBJ puts v = 0 at the bottom of the image.
            mesh.uvs.push(Vec2::new(m.texcoords[2 * i], 1.0 - m.texcoords[2 * i + 1]));
            if m.normals.len() / 3 == n {
                mesh.normals.push(Vec3::from_slice(&m.normals[3 * i..3 * i + 3]));
            }
        }
        for t in m.indices.chunks(3) {
            if t.len() == 3 {
                let idx = [t[0], t[1], t[2]];
                if idx.iter().any(|&i| i as usize >= n) {
                    return Err(Error::Invalid(
                        what,
                        format!("face index {idx:?} is out of range (object has {n} vertices)"),
                    ));
                }
                mesh.triangles.push(idx.map(|i| (i as u64 + base) as u32));
            }
        }
    }
    if let Some(name) = options.object.as_ref().filter(|_| picked == 0) {
        let names: Vec<&str> = models.iter().map(|m| m.name.as_str()).collect();
        return Err(Error::Invalid(what, format!("no object or group named {name:?} (found {names:?})")));
    }
    if !any_normals {
        mesh.normals.clear();
    }
    mesh.normals_from_file = !mesh.normals.is_empty();
    Ok(mesh)
}

#[cfg(feature = "gltf")]
fn load_gltf(path: &Path, options: &LoadOptions) -> Result<Mesh, Error> {
    let what = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| Error::Io(what.clone(), e))?;
    // gltf 1.4 subtracts the 12-byte header from the stated length unchecked (found by fuzzing).
    if let Some(stated) = bytes.strip_prefix(b"glTF").and_then(|rest| rest.get(4..8)) {
        let stated = u32::from_le_bytes([stated[0], stated[1], stated[2], stated[3]]);
        if stated < 12 {
            return Err(Error::Invalid(
                what,
                format!("glb header states a length of {stated} bytes, less than the header itself"),
            ));
        }
    }
    let gltf =
        gltf::Gltf::from_slice(&bytes).map_err(|e| Error::Invalid(what.clone(), format!("glTF: {e}")))?;
    let buffers = gltf::import_buffers(&gltf.document, path.parent(), gltf.blob.clone())
        .map_err(|e| Error::Invalid(what.clone(), format!("glTF buffers: {e}")))?;
    let mut mesh = Mesh::default();
    if gltf.document.extensions_used().any(|e| e == "KHR_texture_transform") {
        mesh.warnings.push("KHR_texture_transform is used but not applied: UVs are taken as stored".into());
    }
    let scene = gltf.document.default_scene().or_else(|| gltf.document.scenes().next());
    let roots: Vec<gltf::Node> = match scene {
        Some(s) => s.nodes().collect(),
        None => gltf.document.nodes().collect(),
    };
    let mut all_normals = true;
    let mut stack: Vec<(gltf::Node, Mat4)> = roots.into_iter().map(|n| (n, Mat4::IDENTITY)).collect();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > 1_000_000 {
            return Err(Error::Invalid(what, "node hierarchy too deep or cyclic".into()));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for child in node.children() {
            stack.push((child, world));
        }
        let Some(m) = node.mesh() else { continue };
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        for prim in m.primitives() {
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(Error::NotSupported(
                    what,
                    format!("primitive mode {:?} (only TRIANGLES)", prim.mode()),
                ));
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));
            // The reader gives nothing both for a missing attribute and for one whose accessor
            // does not fit its buffer; tell the two apart.
            let missing = |semantic: gltf::Semantic, name: String| {
                if prim.get(&semantic).is_some() {
                    Error::Invalid(
                        what.clone(),
                        format!("the {name} accessor lies outside its buffer (bad offset or length)"),
                    )
                } else {
                    Error::Invalid(what.clone(), format!("a primitive has no {name}: relume needs it"))
                }
            };
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| missing(gltf::Semantic::Positions, "POSITION".into()))?
                .collect();
            let uv_name = format!("TEXCOORD_{}", options.uv_set);
            let uvs: Vec<[f32; 2]> = reader
                .read_tex_coords(options.uv_set)
                .ok_or_else(|| missing(gltf::Semantic::TexCoords(options.uv_set), uv_name))?
                .into_f32()
                .collect();
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|n| n.collect());
            let n = positions.len();
            if uvs.len() != n || normals.as_ref().is_some_and(|v| v.len() != n) {
                return Err(Error::Invalid(what, "attribute counts differ within a primitive".into()));
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            let base = mesh.positions.len();
            all_normals &= normals.is_some();
            for i in 0..n {
                mesh.positions.push(world.transform_point3(Vec3::from(positions[i])));
                // glTF puts UV (0, 0) at the top-left, as relume does.
                mesh.uvs.push(Vec2::from(uvs[i]));
                if let Some(ns) = &normals {
                    mesh.normals.push((normal_matrix * Vec3::from(ns[i])).normalize_or_zero());
                }
            }
            for t in indices.chunks(3) {
                if t.len() < 3 {
                    continue;
                }
                if t.iter().any(|&i| i as usize >= n) {
                    return Err(Error::Invalid(
                        what,
                        format!(
                            "index {:?} is out of range (primitive has {n} vertices)",
                            [t[0], t[1], t[2]]
                        ),
                    ));
                }
                mesh.triangles.push([t[0], t[1], t[2]].map(|i| (i as usize + base) as u32));
            }
        }
    }
    if !all_normals {
        mesh.normals.clear();
    }
    mesh.normals_from_file = !mesh.normals.is_empty();
    Ok(mesh)
}

/// Validates a loaded mesh and settles its normals.
fn finish(mesh: &mut Mesh, what: &str, source: NormalSource, max_triangles: usize) -> Result<(), Error> {
    if mesh.triangles.is_empty() {
        return Err(Error::Invalid(what.into(), "the mesh has no faces".into()));
    }
    if mesh.triangles.len() > max_triangles {
        return Err(Error::Invalid(
            what.into(),
            format!("{} triangles is more than the limit of {max_triangles}", mesh.triangles.len()),
        ));
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(Error::Invalid(what.into(), format!("vertex {i} is not finite: {}", mesh.positions[i])));
    }
    if let Some(i) = mesh.uvs.iter().position(|p| !p.is_finite()) {
        return Err(Error::Invalid(what.into(), format!("texture coordinate {i} is not finite")));
    }
    let use_file = match source {
        NormalSource::Auto => mesh.normals_from_file,
        NormalSource::File if !mesh.normals_from_file => {
            return Err(Error::Invalid(what.into(), "--normals file, but the mesh has no normals".into()));
        }
        NormalSource::File => true,
        NormalSource::Smooth | NormalSource::Flat => false,
    };
    if use_file {
        if mesh.normals.iter().any(|n| !n.is_finite()) {
            return Err(Error::Invalid(what.into(), "the file's normals contain NaN or Inf".into()));
        }
        for n in &mut mesh.normals {
            *n = n.normalize_or_zero();
        }
    } else if source == NormalSource::Flat {
        // Give every corner its own vertex, carrying the face normal.
        let (mut p, mut uv, mut n, mut t) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for tri in &mesh.triangles {
            let q = tri.map(|i| mesh.positions[i as usize]);
            let face = (q[1] - q[0]).cross(q[2] - q[0]).normalize_or_zero();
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
            return Err(Error::Invalid(
                "mesh".into(),
                format!(
                    "{n} positions but {} normals and {} UVs: one of each per vertex",
                    self.normals.len(),
                    self.uvs.len()
                ),
            ));
        }
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(Error::Invalid("mesh".into(), format!("triangle {t:?} indexes past {n} vertices")));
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
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        let Some(n) = n.try_normalize() else { continue };
        for k in 0..3 {
            let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            let angle = a.angle_between(b);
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
