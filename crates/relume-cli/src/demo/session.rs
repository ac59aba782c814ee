//! The files of the README's walkthrough ("A session on your own photos"), written by the demo
//! into `session/` so that a reader can run it as written: a mirror-ball photo, a scan with the
//! JPEG its scanner baked, and a probe to relight it under.

use std::io::Write;

use anyhow::{Context, Result};
use relume_probe::{HdrImage, color};
use relume_raster::Mesh;

/// The walkthrough's files, in `session/`.
pub const FILES: [&str; 4] = ["room_ball.exr", "scan.obj", "scan_texture.jpg", "studio.hdr"];

/// The photo's size, and where the ball's square sits in it: the README's `--ball-crop`.
const PHOTO: (usize, usize) = (640, 480);
pub const BALL_AT: (usize, usize) = (168, 48);

/// How many stops darker than the probe the JPEG is stored: the README's `--texture-exposure`,
/// chosen so that the brightest texel of the capture stays below the JPEG's white.
pub const TEXTURE_STOPS: f32 = 5.0;

/// The mirror ball as a photo shows it: its square set in a larger frame of a dim room.
pub fn ball_photo(ball: &HdrImage) -> HdrImage {
    let (bx, by) = BALL_AT;
    let n = ball.width();
    HdrImage::from_fn(PHOTO.0, PHOTO.1, |x, y| {
        if (bx..bx + n).contains(&x) && (by..by + ball.height()).contains(&y) {
            return ball.get(x - bx, y - by);
        }
        // A wall above a table, lit from above.
        let t = y as f32 / PHOTO.1 as f32;
        if t < 0.8 { [0.09 - 0.05 * t, 0.08 - 0.045 * t, 0.07 - 0.04 * t] } else { [0.05, 0.035, 0.02] }
    })
}

/// The mesh as an OBJ with positions, UVs (v up, OBJ's way) and normals.
pub fn obj(mesh: &Mesh, out: &mut impl Write) -> Result<()> {
    writeln!(out, "# relume demo: the bumpy sphere of the walkthrough")?;
    for p in &mesh.positions {
        writeln!(out, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z)?;
    }
    for t in &mesh.uvs {
        writeln!(out, "vt {:.6} {:.6}", t.x, 1.0 - t.y)?;
    }
    for n in &mesh.normals {
        writeln!(out, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z)?;
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        writeln!(out, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")?;
    }
    Ok(())
}

/// The capture as a scanner's sRGB JPEG, `TEXTURE_STOPS` darker than the probe's units.
pub fn jpeg(radiance: &HdrImage, out: &mut impl Write) -> Result<()> {
    let gain = (-TEXTURE_STOPS).exp2();
    let bytes: Vec<u8> = radiance
        .pixels()
        .iter()
        .flat_map(|p| p.map(|c| (color::linear_to_srgb((c * gain).clamp(0.0, 1.0)) * 255.0 + 0.5) as u8))
        .collect();
    let (w, h) = (radiance.width() as u32, radiance.height() as u32);
    image::codecs::jpeg::JpegEncoder::new_with_quality(out, 95)
        .encode(&bytes, w, h, image::ExtendedColorType::Rgb8)
        .context("encoding the scan's JPEG")
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_photo_holds_the_ball_where_the_walkthrough_crops_it() {
        let ball = relume_probe::HdrImage::from_fn(384, 384, |x, y| [x as f32, y as f32, 7.0]);
        let photo = super::ball_photo(&ball);
        let (x, y) = super::BALL_AT;
        assert_eq!(photo.get(x, y), [0.0, 0.0, 7.0]);
        assert_eq!(photo.get(x + 383, y + 383), [383.0, 383.0, 7.0]);
        assert_ne!(photo.get(x - 1, y)[2], 7.0);
        assert_ne!(photo.get(x + 384, y + 384)[2], 7.0);
    }
}
