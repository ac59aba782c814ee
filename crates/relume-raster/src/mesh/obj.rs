//! Wavefront OBJ, read here rather than through `tobj`, because a file as tools write it mixes
//! what relume needs with what it cannot use: faces without texture coordinates, points and
//! lines. tobj fills a face without `vt` with another face's coordinates (or misaligns them),
//! so those faces could be neither skipped nor counted. Polygons are triangulated by `earcut`
//! after projection onto their plane, so a concave face covers its own area and no more.

use std::collections::HashMap;
use std::io::BufRead;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::{LoadOptions, Mesh};
use crate::{Error, ErrorKind};

/// One corner of a face: indices into positions, texture coordinates and normals, [`NONE`]
/// where the corner has no texture coordinate or normal. Twelve bytes, not forty with
/// `Option<usize>`: a scan's faces are most of what its OBJ holds while it is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Corner {
    v: u32,
    vt: u32,
    vn: u32,
}

/// A corner's missing index.
const NONE: u32 = u32::MAX;

/// The file's element lists, before single-indexing.
#[derive(Default)]
struct Parsed {
    positions: Vec<Vec3>,
    uvs: Vec<Vec2>,
    normals: Vec<Vec3>,
    /// The corners of the picked objects' faces, face after face.
    corners: Vec<Corner>,
    /// Where each face's corners end in `corners`.
    face_ends: Vec<usize>,
    /// Every object and group name seen.
    names: Vec<String>,
    /// Faces of the picked objects that have no texture coordinates.
    faces_without_uv: usize,
    /// Point and line elements.
    points_and_lines: usize,
    /// The materials (`usemtl`) the picked faces use, in order of first use.
    materials: Vec<String>,
    /// Every material a face uses, picked or not.
    all_materials: Vec<String>,
    /// The material libraries (`mtllib`) named, relative to the file.
    libraries: Vec<String>,
}

/// Loads an OBJ: every face of every object and group (or only those named by
/// `options.object`, of the material `options.material`), triangulated, single-indexed, with v
/// flipped to top-down UVs.
pub(super) fn load(path: &Path, options: &LoadOptions) -> Result<Mesh, Error> {
    let what = path.display().to_string();
    if options.uv_set != 0 {
        let detail =
            format!("UV set {}: an OBJ holds one set of texture coordinates (vt), set 0", options.uv_set);
        return Err(Error::not_supported(what, detail));
    }
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, &e))?;
    // Read a line at a time: a scan's text is as large as all that is parsed from it.
    let lines = std::io::BufReader::with_capacity(1 << 16, file);
    let parsed = parse(lines, (options.object.as_deref(), options.material.as_deref()), path)?;
    if let Some(name) = options.object.as_ref().filter(|n| !parsed.names.contains(n)) {
        let found = match &parsed.names {
            none if none.is_empty() => "the file names none".to_string(),
            names => format!("found {names:?}"),
        };
        return Err(Error::invalid(&what, format!("no object or group named {name:?} ({found})")));
    }
    if let Some(name) = options.material.as_ref().filter(|n| !parsed.all_materials.contains(n)) {
        let found = match &parsed.all_materials {
            none if none.is_empty() => "its faces use none".to_string(),
            names => format!("found {names:?}"),
        };
        return Err(Error::invalid(&what, format!("no faces of a material named {name:?} ({found})")));
    }
    if parsed.face_ends.is_empty() && parsed.faces_without_uv > 0 {
        let detail = format!(
            "none of its {} faces has texture coordinates (vt): relume needs UVs",
            parsed.faces_without_uv
        );
        return Err(Error::new(&what, ErrorKind::NoUvs, detail));
    }
    let mut mesh = single_index(&parsed, &what)?;
    if parsed.faces_without_uv > 0 {
        mesh.warnings.push(match parsed.faces_without_uv {
            1 => "1 face has no texture coordinates and was skipped".to_owned(),
            n => format!("{n} faces have no texture coordinates and were skipped"),
        });
    }
    if parsed.points_and_lines > 0 {
        mesh.warnings.push(format!("{} point and line elements were skipped", parsed.points_and_lines));
    }
    let pages = diffuse_maps(path, &parsed);
    let mut maps: Vec<&String> = pages.iter().map(|(_, map)| map).collect();
    maps.sort_unstable();
    maps.dedup();
    if maps.len() > 1 {
        mesh.texture_pages = pages;
    }
    Ok(mesh)
}

/// The triangles of every face of the OBJ at `path`, of any object or material: a polygon of
/// n corners is n − 2 triangles. Counted a line at a time, without parsing a number.
pub(super) fn triangle_count(path: &Path) -> Result<u64, Error> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, &e))?;
    let mut lines = std::io::BufReader::with_capacity(1 << 16, file);
    let (mut bytes, mut triangles) = (Vec::new(), 0u64);
    loop {
        bytes.clear();
        if lines.read_until(b'\n', &mut bytes).map_err(|e| Error::io(path, &e))? == 0 {
            return Ok(triangles);
        }
        let line = bytes.split(|b| *b == b'#').next().unwrap_or(&[]);
        let mut words = line.split(u8::is_ascii_whitespace).filter(|w| !w.is_empty());
        if words.next() == Some(b"f".as_slice()) {
            triangles += (words.count() as u64).saturating_sub(2);
        }
    }
}

/// The largest material library read: thousands of materials fit in far less.
const MAX_LIBRARY_BYTES: u64 = 16 << 20;

/// The materials the picked faces use that name a diffuse texture (`map_Kd`), with it, as the
/// file's material libraries name them; none where a library cannot be read, since a missing
/// .mtl says nothing about the textures.
fn diffuse_maps(path: &Path, parsed: &Parsed) -> Vec<(String, String)> {
    let mut maps = Vec::new();
    for library in &parsed.libraries {
        // One `mtllib` may name several files, or one whose name has spaces.
        let whole = path.with_file_name(library);
        let files = if whole.exists() {
            vec![whole]
        } else {
            library.split_whitespace().map(|name| path.with_file_name(name)).collect()
        };
        for file in files {
            add_diffuse_maps(&file, &parsed.materials, &mut maps);
        }
    }
    maps
}

/// Adds the `used` materials of the library `file` that name a `map_Kd`, with its file, to
/// `maps`.
fn add_diffuse_maps(file: &Path, used: &[String], maps: &mut Vec<(String, String)>) {
    // Only a plain file of a library's size: a FIFO or a device named here would block or
    // never end, and the warning is not worth either.
    let plain = std::fs::metadata(file).is_ok_and(|m| m.is_file() && m.len() <= MAX_LIBRARY_BYTES);
    let Some(text) = plain.then(|| std::fs::read_to_string(file).ok()).flatten() else { return };
    let mut material = None;
    for line in text.lines().map(str::trim) {
        let (keyword, rest) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
        match keyword {
            "newmtl" => material = Some(rest.trim()),
            // Options such as `-s 1 1 1` come first: the file is the last word.
            "map_Kd" if material.is_some_and(|m| used.iter().any(|u| u == m)) => {
                let map = rest.split_whitespace().last().unwrap_or("").to_string();
                let material = material.unwrap_or("").to_string();
                if !maps.iter().any(|(m, _)| *m == material) {
                    maps.push((material, map));
                }
            }
            _ => {}
        }
    }
}

impl Parsed {
    /// The face whose corners are `words`, of `material`, on line `line`: kept where every
    /// corner has a texture coordinate, else counted as without.
    fn add_face(
        &mut self,
        words: std::str::SplitWhitespace,
        material: Option<&String>,
        line: usize,
        what: &str,
    ) -> Result<(), Error> {
        let start = self.corners.len();
        for word in words {
            let c = corner(word, self, line, what)?;
            self.corners.push(c);
        }
        let count = self.corners.len() - start;
        if count < 3 {
            let detail = format!("line {line}: a face needs three corners, this one has {count}");
            return Err(Error::invalid(what, detail));
        }
        if let Some(m) = material.filter(|m| !self.materials.contains(m)) {
            self.materials.push(m.clone());
        }
        if self.corners[start..].iter().all(|c| c.vt != NONE) {
            self.face_ends.push(self.corners.len());
        } else {
            self.corners.truncate(start);
            self.faces_without_uv += 1;
        }
        Ok(())
    }
}

/// Reads every line; faces of objects other than `object`, or of materials other than
/// `material`, are left out.
fn parse(
    mut lines: impl BufRead,
    (object, material_picked): (Option<&str>, Option<&str>),
    path: &Path,
) -> Result<Parsed, Error> {
    let what = &path.display().to_string();
    let mut p = Parsed::default();
    let (mut current, mut material): (Option<String>, Option<String>) = (None, None);
    let picked = |current: Option<&str>, material: Option<&str>| {
        object.is_none_or(|o| current == Some(o)) && material_picked.is_none_or(|m| material == Some(m))
    };
    let mut bytes = Vec::new();
    for number in 0.. {
        bytes.clear();
        if lines.read_until(b'\n', &mut bytes).map_err(|e| Error::io(path, &e))? == 0 {
            break;
        }
        let text = String::from_utf8_lossy(&bytes);
        let line = text.split('#').next().unwrap_or("").trim();
        let mut words = line.split_whitespace();
        let Some(keyword) = words.next() else { continue };
        let bad = |detail: String| Error::invalid(what, format!("line {}: {detail}", number + 1));
        // The first `need` to `most` (at most 3) numbers of a `v`, `vt` or `vn` line, the rest
        // 0 (a `vt` may give u alone).
        let numbers =
            |words: std::str::SplitWhitespace, need: usize, most: usize| -> Result<[f32; 3], Error> {
                let mut values = [0.0f32; 3];
                let mut count = 0;
                for (value, word) in values.iter_mut().zip(words.take(most)) {
                    *value = word.parse().map_err(|_| bad(format!("{keyword}: not a number")))?;
                    count += 1;
                }
                if count < need {
                    return Err(bad(format!("{keyword}: {count} numbers, expected {need}")));
                }
                Ok(values)
            };
        match keyword {
            "v" => {
                let c = numbers(words, 3, 3)?;
                p.positions.push(Vec3::new(c[0], c[1], c[2]));
            }
            "vt" => {
                let c = numbers(words, 1, 2)?;
                p.uvs.push(Vec2::new(c[0], c[1]));
            }
            "vn" => {
                let c = numbers(words, 3, 3)?;
                p.normals.push(Vec3::new(c[0], c[1], c[2]));
            }
            "o" | "g" => {
                let name = words.collect::<Vec<_>>().join(" ");
                if !p.names.contains(&name) {
                    p.names.push(name.clone());
                }
                current = Some(name);
            }
            "usemtl" => {
                let name = words.collect::<Vec<_>>().join(" ");
                if !p.all_materials.contains(&name) {
                    p.all_materials.push(name.clone());
                }
                material = Some(name);
            }
            "mtllib" => p.libraries.push(words.collect::<Vec<_>>().join(" ")),
            "f" if picked(current.as_deref(), material.as_deref()) => {
                p.add_face(words, material.as_ref(), number + 1, what)?;
            }
            "l" | "p" if picked(current.as_deref(), material.as_deref()) => p.points_and_lines += 1,
            _ => {}
        }
    }
    Ok(p)
}

/// Parses `v`, `v/vt`, `v//vn` or `v/vt/vn`, with negative indices counting back from the
/// elements read so far, and checks each index.
fn corner(word: &str, p: &Parsed, line: usize, what: &str) -> Result<Corner, Error> {
    let mut parts = word.split('/');
    let index = |text: Option<&str>, count: usize, kind: &str| -> Result<u32, Error> {
        let Some(text) = text.filter(|t| !t.is_empty()) else { return Ok(NONE) };
        let i: i64 = text
            .parse()
            .map_err(|_| Error::invalid(what, format!("line {line}: bad {kind} index {text:?}")))?;
        let resolved = if i < 0 { count as i64 + i } else { i - 1 };
        if i == 0 || resolved < 0 || resolved >= count as i64 {
            return Err(Error::invalid(
                what,
                format!("line {line}: face {kind} index {i} is out of range ({count} read)"),
            ));
        }
        u32::try_from(resolved).ok().filter(|r| *r != NONE).ok_or_else(|| {
            Error::new(what, ErrorKind::TooManyTriangles, format!("line {line}: more than 2^32 - 1 {kind}s"))
        })
    };
    let v = index(parts.next(), p.positions.len(), "vertex")?;
    if v == NONE {
        return Err(Error::invalid(what, format!("line {line}: a face corner without a vertex")));
    }
    let vt = index(parts.next(), p.uvs.len(), "texture coordinate")?;
    let vn = index(parts.next(), p.normals.len(), "normal")?;
    Ok(Corner { v, vt, vn })
}

/// One vertex per distinct corner; triangles from every face. Normals come from the file only
/// when every corner has one.
fn single_index(p: &Parsed, what: &str) -> Result<Mesh, Error> {
    let mut mesh = Mesh::default();
    let mut index: HashMap<Corner, u32> = HashMap::new();
    let all_normals = p.corners.iter().all(|c| c.vn != NONE);
    let mut triangulator = Triangulator::default();
    let (mut ids, mut points) = (Vec::new(), Vec::new());
    let starts = std::iter::once(0).chain(p.face_ends.iter().copied());
    for (start, end) in starts.zip(&p.face_ends) {
        let face = &p.corners[start..*end];
        ids.clear();
        ids.extend(face.iter().map(|c| {
            *index.entry(*c).or_insert_with(|| {
                mesh.positions.push(p.positions[c.v as usize]);
                // OBJ puts v = 0 at the bottom of the image; every corner kept has a vt.
                let uv = p.uvs[c.vt as usize];
                mesh.uvs.push(Vec2::new(uv.x, 1.0 - uv.y));
                if all_normals {
                    mesh.normals.push(p.normals[c.vn as usize]);
                }
                (mesh.positions.len() - 1) as u32
            })
        }));
        points.clear();
        points.extend(face.iter().map(|c| p.positions[c.v as usize]));
        for t in triangulator.triangles(&points) {
            mesh.triangles.push(t.map(|k| ids[k]));
        }
    }
    if mesh.positions.len() > u32::MAX as usize {
        return Err(Error::new(what, ErrorKind::TooManyTriangles, "more than 2^32 vertices"));
    }
    mesh.normals_from_file = all_normals && !mesh.normals.is_empty();
    Ok(mesh)
}

/// Polygons into triangles, reusing earcut's buffers across faces.
#[derive(Default)]
struct Triangulator {
    earcut: earcut::Earcut<f64>,
    flat: Vec<[f64; 2]>,
    out: Vec<usize>,
    /// The last polygon's triangles.
    triangles: Vec<[usize; 3]>,
}

impl Triangulator {
    /// The corners of `polygon` (indices into it) as triangles wound like the polygon: a
    /// triangle as it is, a convex or concave n-gon by ear clipping on its plane. A polygon
    /// with no plane (all corners on a line) gives its fan, whose triangles are degenerate
    /// and counted as such by the rasteriser.
    fn triangles(&mut self, polygon: &[Vec3]) -> &[[usize; 3]] {
        let n = polygon.len();
        self.triangles.clear();
        if n == 3 {
            self.triangles.push([0, 1, 2]);
            return &self.triangles;
        }
        let corners: Vec<[f64; 3]> = polygon.iter().map(|p| p.as_dvec3().to_array()).collect();
        if !earcut::utils3d::project3d_to_2d(&corners, n, &mut self.flat) {
            self.triangles.extend((1..n - 1).map(|k| [0, k, k + 1]));
            return &self.triangles;
        }
        self.earcut.earcut(self.flat.iter().copied(), &[] as &[usize], &mut self.out);
        // Newell's normal of the polygon: each triangle must face the same way.
        let normal = (0..n).fold(Vec3::ZERO, |acc, i| acc + polygon[i].cross(polygon[(i + 1) % n]));
        self.triangles.extend(self.out.chunks_exact(3).map(|t| {
            let face = (polygon[t[1]] - polygon[t[0]]).cross(polygon[t[2]] - polygon[t[0]]);
            if face.dot(normal) < 0.0 { [t[0], t[2], t[1]] } else { [t[0], t[1], t[2]] }
        }));
        &self.triangles
    }
}
