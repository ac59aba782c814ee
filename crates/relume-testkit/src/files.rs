//! Test files written by hand, the way other tools write them, so that relume's readers are
//! tested against bytes its writers did not produce.

use std::fmt::Write as _;

/// A little-endian colour PFM: rows stored bottom to top, as the format says. Any value,
/// NaN and infinity included (relume's own writer refuses them).
pub fn pfm(width: usize, height: usize, pixels: &[[f32; 3]]) -> Vec<u8> {
    assert_eq!(pixels.len(), width * height, "pixels and size disagree");
    let mut bytes = format!("PF\n{width} {height}\n-1.0\n").into_bytes();
    for y in (0..height).rev() {
        for p in &pixels[y * width..(y + 1) * width] {
            for c in p {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    bytes
}

/// OBJ text for a triangle mesh: positions, UVs with v flipped to OBJ's bottom-up convention
/// (`uvs` have (0, 0) at the top-left), normals when there is one per vertex, and 1-based faces.
pub fn obj(positions: &[[f32; 3]], uvs: &[[f32; 2]], normals: &[[f32; 3]], triangles: &[[u32; 3]]) -> String {
    let mut text = String::new();
    for p in positions {
        let _ = writeln!(text, "v {} {} {}", p[0], p[1], p[2]);
    }
    for t in uvs {
        let _ = writeln!(text, "vt {} {}", t[0], 1.0 - t[1]);
    }
    let with_normals = normals.len() == positions.len();
    if with_normals {
        for n in normals {
            let _ = writeln!(text, "vn {} {} {}", n[0], n[1], n[2]);
        }
    }
    for t in triangles {
        let [a, b, c] = t.map(|i| i + 1);
        if with_normals {
            let _ = writeln!(text, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
        } else {
            let _ = writeln!(text, "f {a}/{a} {b}/{b} {c}/{c}");
        }
    }
    text
}
