//! Binary glTF 2.0 (.glb) out: a mesh whose parts each have a base-colour texture, the
//! relightable asset a delit capture becomes. The JSON is written here rather than through
//! `gltf`'s types: its shape is fixed and small, and its one name from the input, each
//! material's, goes through the JSON crate's escaping.

use std::io::Write;

use glam::Vec3;

use super::Mesh;
use crate::Error;

/// glTF's constants (glTF 2.0, 5.1 and 5.26): component types, buffer targets, and the
/// sampler's filters and wrap.
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const LINEAR: u32 = 9729;
const LINEAR_MIPMAP_LINEAR: u32 = 9987;
const REPEAT: u32 = 10497;

/// The most a .glb can hold: its header states its length in 32 bits.
const MAX_GLB_BYTES: u64 = u32::MAX as u64;

/// One buffer view: where its bytes start in the binary chunk, how many, and its target.
struct View {
    offset: usize,
    length: usize,
    target: Option<u32>,
}

/// One part of an asset: its material's name, its faces and the bytes of its base-colour PNG.
#[derive(Clone, Copy, Debug)]
pub struct AssetPart<'a> {
    /// The material's name, as a texture page is known (a material of the input, a UDIM tile).
    pub name: &'a str,
    /// The faces.
    pub mesh: &'a Mesh,
    /// The base colour, a PNG file's bytes.
    pub png: &'a [u8],
}

/// Encodes `parts` as a .glb: one node and one mesh, with a primitive per part whose material,
/// named as the part is, takes the part's PNG as its base colour, with metalness 0 and roughness 1: glTF's base
/// colour is a dielectric's diffuse albedo, and the roughest surface is the nearest to
/// Lambert's. UVs are written as stored, since relume's and glTF's both put (0, 0) at the
/// top-left; the textures repeat, as relume wraps UVs outside [0, 1]. `what` names the output
/// in errors.
pub fn encode_glb(parts: &[AssetPart], what: &str, out: &mut impl Write) -> Result<(), Error> {
    let mut bin = Vec::new();
    let mut views = Vec::new();
    let mut add = |bytes: &[u8], target: Option<u32>| {
        // Every view starts on 4 bytes, as accessors of 4-byte components need.
        bin.resize(bin.len().next_multiple_of(4), 0);
        views.push(View { offset: bin.len(), length: bytes.len(), target });
        bin.extend_from_slice(bytes);
        views.len() - 1
    };
    let mut primitives = Vec::new();
    for &AssetPart { name, mesh, png } in parts {
        let positions = add(&floats(mesh.positions.iter().flat_map(|p| p.to_array())), Some(ARRAY_BUFFER));
        let normals = (mesh.normals.len() == mesh.positions.len()).then(|| {
            // glTF asks for unit normals; a vertex only degenerate triangles use may have none.
            let unit = |n: &Vec3| if n.length_squared() > 0.0 { *n } else { Vec3::Y };
            add(&floats(mesh.normals.iter().flat_map(|n| unit(n).to_array())), Some(ARRAY_BUFFER))
        });
        let uvs = add(&floats(mesh.uvs.iter().flat_map(|uv| uv.to_array())), Some(ARRAY_BUFFER));
        let indices: Vec<u8> = mesh.triangles.iter().flatten().flat_map(|i| i.to_le_bytes()).collect();
        let indices = add(&indices, Some(ELEMENT_ARRAY_BUFFER));
        let image = add(png, None);
        primitives.push(Primitive { name, mesh, positions, normals, uvs, indices, image });
    }
    bin.resize(bin.len().next_multiple_of(4), 0);
    let mut json = document(&primitives, &views, bin.len()).into_bytes();
    // The JSON chunk is padded with spaces, the binary one with zeros (glTF 2.0, 4.4.3).
    json.resize(json.len().next_multiple_of(4), b' ');
    let total = 12 + 8 + json.len() as u64 + 8 + bin.len() as u64;
    if total > MAX_GLB_BYTES {
        let detail = format!("a .glb holds at most 4 GiB, and these meshes and textures need {total} bytes");
        return Err(Error::not_supported(what, detail));
    }
    let io = |e: std::io::Error| Error::invalid(what, format!("write failed: {e}"));
    out.write_all(b"glTF").map_err(io)?;
    for word in [2, total as u32, json.len() as u32, 0x4E4F_534A] {
        out.write_all(&u32::to_le_bytes(word)).map_err(io)?;
    }
    out.write_all(&json).map_err(io)?;
    for word in [bin.len() as u32, 0x004E_4942] {
        out.write_all(&u32::to_le_bytes(word)).map_err(io)?;
    }
    out.write_all(&bin).map_err(io)
}

/// `text` as a JSON string, quoted and escaped by the JSON crate `gltf` reads with.
fn json_string(text: &str) -> String {
    gltf::json::Value::from(text).to_string()
}

/// Little-endian bytes of `values`, as glTF's buffers store floats.
fn floats(values: impl Iterator<Item = f32>) -> Vec<u8> {
    values.flat_map(f32::to_le_bytes).collect()
}

/// One part's primitive: its material's name, its mesh and the buffer views of its attributes, indices and image.
struct Primitive<'a> {
    name: &'a str,
    mesh: &'a Mesh,
    positions: usize,
    normals: Option<usize>,
    uvs: usize,
    indices: usize,
    image: usize,
}

/// The JSON document of [`encode_glb`], over one buffer of `buffer_bytes` that `views` cut.
/// Accessors follow the parts in order; part k has material, texture and image k.
fn document(primitives: &[Primitive], views: &[View], buffer_bytes: usize) -> String {
    let vec3 = |v: Vec3| format!("[{}, {}, {}]", v.x, v.y, v.z);
    let (mut accessors, mut meshes, mut materials, mut textures, mut images) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut accessor = |view: usize, count: usize, kind: &str, component: u32, bounds: String| {
        accessors.push(format!(
            r#"{{"bufferView": {view}, "componentType": {component}, "count": {count}, "type": "{kind}"{bounds}}}"#
        ));
        accessors.len() - 1
    };
    for (k, p) in primitives.iter().enumerate() {
        let n = p.mesh.positions.len();
        let (lo, hi) = p
            .mesh
            .positions
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), q| (lo.min(*q), hi.max(*q)));
        let bounds = format!(r#", "min": {}, "max": {}"#, vec3(lo), vec3(hi));
        let mut attributes =
            vec![format!(r#""POSITION": {}"#, accessor(p.positions, n, "VEC3", FLOAT, bounds))];
        if let Some(view) = p.normals {
            attributes.push(format!(r#""NORMAL": {}"#, accessor(view, n, "VEC3", FLOAT, String::new())));
        }
        attributes.push(format!(r#""TEXCOORD_0": {}"#, accessor(p.uvs, n, "VEC2", FLOAT, String::new())));
        let indices = accessor(p.indices, 3 * p.mesh.triangles.len(), "SCALAR", UNSIGNED_INT, String::new());
        meshes.push(format!(
            r#"{{"attributes": {{{}}}, "indices": {indices}, "material": {k}}}"#,
            attributes.join(", ")
        ));
        materials.push(format!(
            r#"{{"name": {}, "pbrMetallicRoughness": {{"baseColorTexture": {{"index": {k}}}, "metallicFactor": 0, "roughnessFactor": 1}}}}"#,
            json_string(p.name)
        ));
        textures.push(format!(r#"{{"sampler": 0, "source": {k}}}"#));
        images.push(format!(r#"{{"bufferView": {}, "mimeType": "image/png"}}"#, p.image));
    }
    let views: Vec<String> = views
        .iter()
        .map(|v| {
            let target = v.target.map_or(String::new(), |t| format!(r#", "target": {t}"#));
            format!(r#"{{"buffer": 0, "byteOffset": {}, "byteLength": {}{target}}}"#, v.offset, v.length)
        })
        .collect();
    format!(
        r#"{{"asset": {{"version": "2.0", "generator": "relume {}"}}, "scene": 0, "scenes": [{{"nodes": [0]}}],
"nodes": [{{"mesh": 0}}],
"meshes": [{{"primitives": [{}]}}],
"materials": [{}],
"textures": [{}],
"samplers": [{{"magFilter": {LINEAR}, "minFilter": {LINEAR_MIPMAP_LINEAR}, "wrapS": {REPEAT}, "wrapT": {REPEAT}}}],
"images": [{}],
"buffers": [{{"byteLength": {buffer_bytes}}}],
"bufferViews": [{}],
"accessors": [{}]}}"#,
        env!("CARGO_PKG_VERSION"),
        meshes.join(", "),
        materials.join(", "),
        textures.join(", "),
        images.join(", "),
        views.join(", "),
        accessors.join(", ")
    )
}
