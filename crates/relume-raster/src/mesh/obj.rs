//! Wavefront OBJ through `tobj`.

use std::path::Path;

use glam::{Vec2, Vec3};

use super::{LoadOptions, Mesh};
use crate::{Error, ErrorKind};

pub(super) fn load(path: &Path, options: &LoadOptions) -> Result<Mesh, Error> {
    let what = path.display().to_string();
    // tobj reads the whole file; make sure it is one and readable first.
    std::fs::metadata(path).map_err(|e| Error::io(path, &e))?;
    let load = tobj::LoadOptions { single_index: true, triangulate: true, ..Default::default() };
    let (models, _materials) =
        tobj::load_obj(path, &load).map_err(|e| Error::invalid(&what, format!("OBJ: {e}")))?;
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
            return Err(Error::new(
                what,
                ErrorKind::NoUvs,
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
                    return Err(Error::invalid(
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
        return Err(Error::invalid(what, format!("no object or group named {name:?} (found {names:?})")));
    }
    if !any_normals {
        mesh.normals.clear();
    }
    mesh.normals_from_file = !mesh.normals.is_empty();
    Ok(mesh)
}
