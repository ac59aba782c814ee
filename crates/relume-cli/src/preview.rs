//! How a linear image is shown: its exposure chosen from its own light, and labels drawn on
//! `--compare` panels.

use font8x8::UnicodeFonts;
use relume_probe::{HdrImage, luminance};

use crate::values::Exposure;

/// Middle grey: where the photographic key puts the log-average luminance.
const MIDDLE_GREY: f64 = 0.18;

/// The exposure in stops that `exposure` asks for on `image`: `auto` puts the log-average
/// luminance, exp(mean ln(ε + Y)), at middle grey (Reinhard et al. 2002's key). The mean is
/// over the pixels with light: a black pixel looks the same at any exposure, and a render on
/// a black background, or a texture's empty gutter, would otherwise drag the key down and
/// blow the object out white (+14 EV for Spot under Venice on black).
pub fn stops(exposure: Exposure, image: &HdrImage) -> f32 {
    match exposure {
        Exposure::Stops(ev) => ev,
        Exposure::Auto => {
            let lit = image.pixels().iter().map(|p| luminance(*p) as f64).filter(|&y| y > 0.0);
            let (sum, count) = lit.fold((0.0, 0usize), |(sum, count), y| (sum + (1e-6 + y).ln(), count + 1));
            if count == 0 {
                return 0.0;
            }
            let log_mean = sum / count as f64;
            (MIDDLE_GREY / log_mean.exp()).log2().clamp(-100.0, 100.0) as f32
        }
    }
}

/// Draws `text` in 8 × 8 glyphs scaled by `scale`, with a one-pixel dark outline, at pixel
/// `(x0, y0)` of `image`, in linear radiance `value` (chosen so that it shows white after the
/// preview's exposure).
pub fn label(image: &mut HdrImage, (x0, y0): (usize, usize), text: &str, scale: usize, value: f32) {
    let mut ink = vec![false; image.width() * image.height()];
    for (k, c) in text.chars().enumerate() {
        let Some(glyph) = font8x8::BASIC_FONTS.get(c) else { continue };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits >> col & 1 == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let (x, y) = (x0 + (k * 8 + col) * scale + dx, y0 + row * scale + dy);
                        if x < image.width() && y < image.height() {
                            ink[y * image.width() + x] = true;
                        }
                    }
                }
            }
        }
    }
    let w = image.width();
    for i in 0..ink.len() {
        let (x, y) = (i % w, i / w);
        let near = |dx: i64, dy: i64| {
            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
            nx >= 0
                && ny >= 0
                && (nx as usize) < w
                && (ny as usize) < image.height()
                && ink[ny as usize * w + nx as usize]
        };
        if ink[i] {
            image.set(x, y, [value; 3]);
        } else if [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|&(dx, dy)| near(dx, dy)) {
            image.set(x, y, [0.0; 3]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_exposure_puts_a_grey_image_at_middle_grey_and_labels_ink_their_glyphs() {
        let image = HdrImage::filled(8, 8, [0.72; 3]);
        // 0.72 is two stops over 0.18.
        assert!((stops(Exposure::Auto, &image) + 2.0).abs() < 1e-4);
        assert_eq!(stops(Exposure::Stops(1.5), &image), 1.5);
        // The same grey on a black background nine times its size, and an image all black.
        let mut framed = HdrImage::filled(30, 30, [0.0; 3]);
        (0..100).for_each(|i| framed.set(i % 10, i / 10, [0.72; 3]));
        assert!((stops(Exposure::Auto, &framed) + 2.0).abs() < 1e-4);
        assert_eq!(stops(Exposure::Auto, &HdrImage::filled(4, 4, [0.0; 3])), 0.0);
        let mut panel = HdrImage::filled(40, 12, [0.5; 3]);
        label(&mut panel, (2, 2), "I", 1, 9.0);
        let inked = panel.pixels().iter().filter(|p| p[0] == 9.0).count();
        // font8x8's "I" has 6 rows of 4 pixels and 2 rows of 2 (its serifs and stem).
        assert!((10..=24).contains(&inked), "{inked}");
        assert!(panel.pixels().iter().any(|p| p[0] == 0.0), "an outline");
    }
}
