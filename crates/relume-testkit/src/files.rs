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

/// An uncompressed, scan-line OpenEXR file of half-float RGB pixels, all zero, laid out by
/// hand from the OpenEXR file layout: its header and offset table, the header of each scan
/// line's chunk with its offset, and the whole file's length. A test can write the header alone
/// into a file set to that length (sparse) to stand for a huge image without its pixels.
pub struct ExrLayout {
    /// Magic number, version, attributes and the offset table.
    pub header: Vec<u8>,
    /// Each chunk's offset and its header: the line's y and the byte count of its B, G and R rows.
    pub chunks: Vec<(u64, [u8; 8])>,
    /// The length of the whole file.
    pub total: u64,
}

/// The layout of a `width` x `height` uncompressed half RGB OpenEXR file.
pub fn exr_layout(width: usize, height: usize) -> ExrLayout {
    fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
        for text in [name, kind] {
            out.extend_from_slice(text.as_bytes());
            out.push(0);
        }
        out.extend_from_slice(&(value.len() as i32).to_le_bytes());
        out.extend_from_slice(value);
    }
    let mut out = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    let mut channels = Vec::new();
    for name in ["B", "G", "R"] {
        channels.extend_from_slice(name.as_bytes());
        channels.push(0);
        // HALF; not linear and three reserved bytes; x and y sampling 1.
        channels.extend_from_slice(&1i32.to_le_bytes());
        channels.extend_from_slice(&[0, 0, 0, 0]);
        channels.extend_from_slice(&1i32.to_le_bytes());
        channels.extend_from_slice(&1i32.to_le_bytes());
    }
    channels.push(0);
    attribute(&mut out, "channels", "chlist", &channels);
    attribute(&mut out, "compression", "compression", &[0]);
    let window: Vec<u8> =
        [0i32, 0, width as i32 - 1, height as i32 - 1].iter().flat_map(|v| v.to_le_bytes()).collect();
    attribute(&mut out, "dataWindow", "box2i", &window);
    attribute(&mut out, "displayWindow", "box2i", &window);
    attribute(&mut out, "lineOrder", "lineOrder", &[0]);
    attribute(&mut out, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    attribute(&mut out, "screenWindowCenter", "v2f", &[0; 8]);
    attribute(&mut out, "screenWindowWidth", "float", &1f32.to_le_bytes());
    out.push(0);
    let line = 8 + width as u64 * 6;
    let first = out.len() as u64 + 8 * height as u64;
    let mut chunks = Vec::with_capacity(height);
    for y in 0..height {
        let offset = first + y as u64 * line;
        out.extend_from_slice(&offset.to_le_bytes());
        let mut chunk = [0u8; 8];
        chunk[..4].copy_from_slice(&(y as i32).to_le_bytes());
        chunk[4..].copy_from_slice(&((width * 6) as i32).to_le_bytes());
        chunks.push((offset, chunk));
    }
    ExrLayout { header: out, chunks, total: first + height as u64 * line }
}

/// EXIF as a camera writes it, TIFF-structured and little-endian, from IFD0's header on (what
/// follows `Exif\0\0` in a JPEG's APP1): IFD0 points to an Exif IFD holding ExposureTime
/// (`seconds` as numerator/denominator), FNumber (tenths) and ISO, each `None` left out.
pub fn exif(seconds: Option<(u32, u32)>, f_number_tenths: Option<u32>, iso: Option<u16>) -> Vec<u8> {
    let mut entries: Vec<(u16, u16, u32, u32)> = Vec::new();
    let mut rationals: Vec<(u32, u32)> = Vec::new();
    // Tag, type (5 RATIONAL, 3 SHORT), count, and the value or the index of its rational.
    if let Some(t) = seconds {
        entries.push((0x829a, 5, 1, rationals.len() as u32));
        rationals.push(t);
    }
    if let Some(n) = f_number_tenths {
        entries.push((0x829d, 5, 1, rationals.len() as u32));
        rationals.push((n, 10));
    }
    if let Some(i) = iso {
        entries.push((0x8827, 3, 1, u32::from(i)));
    }
    let ifd0_len = 2 + 12 + 4;
    let exif_at = 8 + ifd0_len;
    let rationals_at = exif_at + 2 + 12 * entries.len() + 4;
    let mut out = b"II*\0".to_vec();
    out.extend_from_slice(&8u32.to_le_bytes());
    // IFD0: one entry, the ExifIFDPointer.
    out.extend_from_slice(&1u16.to_le_bytes());
    for v in [0x8769u16, 4] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&1u32.to_le_bytes());
    out.extend_from_slice(&(exif_at as u32).to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, kind, count, value) in &entries {
        out.extend_from_slice(&tag.to_le_bytes());
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
        let stored = if *kind == 5 { (rationals_at + 8 * *value as usize) as u32 } else { *value };
        out.extend_from_slice(&stored.to_le_bytes());
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    for (n, d) in rationals {
        out.extend_from_slice(&n.to_le_bytes());
        out.extend_from_slice(&d.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_hand_laid_exr_is_one_the_exr_crate_reads_with_zero_pixels() {
        let layout = super::exr_layout(5, 3);
        let mut bytes = layout.header.clone();
        bytes.resize(layout.total as usize, 0);
        for (offset, chunk) in &layout.chunks {
            bytes[*offset as usize..*offset as usize + 8].copy_from_slice(chunk);
        }
        let path = std::env::temp_dir().join(format!("relume-testkit-{}.exr", std::process::id()));
        std::fs::write(&path, bytes).unwrap();
        let image = exr::prelude::read_first_rgba_layer_from_file(
            &path,
            |size, _| vec![[9f32; 4]; size.area()],
            |pixels: &mut Vec<[f32; 4]>, p, (r, g, b, a): (f32, f32, f32, f32)| {
                pixels[p.y() * 5 + p.x()] = [r, g, b, a]
            },
        );
        let _ = std::fs::remove_file(&path);
        let pixels = image.map(|i| i.layer_data.channel_data.pixels).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(pixels.len(), 15);
        assert!(pixels.iter().all(|p| p[..3] == [0.0; 3]), "{pixels:?}");
    }
}
