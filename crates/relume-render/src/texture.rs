//! Textures read through a mip-map, so that a minified texture is filtered, not aliased.

use relume_probe::HdrImage;

/// A box-filtered pyramid of a texture, finest first. UV (0, 0) is the top-left corner.
pub struct MipMap {
    levels: Vec<HdrImage>,
}

impl MipMap {
    /// Builds every level down to 1 × 1; odd sizes average the texels they cover.
    pub fn new(image: &HdrImage) -> MipMap {
        let mut levels = vec![image.clone()];
        while let Some(last) = levels.last().filter(|l| l.width() > 1 || l.height() > 1) {
            let (w, h) = (last.width().div_ceil(2), last.height().div_ceil(2));
            let next = HdrImage::from_fn(w, h, |x, y| {
                let (mut sum, mut n) = ([0.0f32; 3], 0.0f32);
                for fy in 2 * y..(2 * y + 2).min(last.height()) {
                    for fx in 2 * x..(2 * x + 2).min(last.width()) {
                        let p = last.get(fx, fy);
                        for c in 0..3 {
                            sum[c] += p[c];
                        }
                        n += 1.0;
                    }
                }
                sum.map(|s| s / n)
            });
            levels.push(next);
        }
        MipMap { levels }
    }

    /// Width and height of the finest level.
    pub fn size(&self) -> (usize, usize) {
        (self.levels[0].width(), self.levels[0].height())
    }

    /// Bilinear lookup at `uv` in level `level`, wrapping (textures repeat).
    fn bilinear(&self, level: usize, uv: [f32; 2]) -> [f32; 3] {
        let img = &self.levels[level.min(self.levels.len() - 1)];
        let (w, h) = (img.width() as i64, img.height() as i64);
        let fx = uv[0] * w as f32 - 0.5;
        let fy = uv[1] * h as f32 - 0.5;
        let (x0, y0) = (relume_probe::mapping::floor(fx), relume_probe::mapping::floor(fy));
        let (tx, ty) = (fx - x0, fy - y0);
        // Wrap once per axis, dividing only off the texture; the neighbour wraps by a comparison.
        let wrap = |v: i64, n: i64| if (0..n).contains(&v) { v } else { v.rem_euclid(n) };
        let (x0, y0) = (wrap(x0 as i64, w), wrap(y0 as i64, h));
        let (x1, y1) = (if x0 + 1 == w { 0 } else { x0 + 1 }, if y0 + 1 == h { 0 } else { y0 + 1 });
        let at = |x: i64, y: i64| img.get(x as usize, y as usize);
        let (a, b, c, d) = (at(x0, y0), at(x1, y0), at(x0, y1), at(x1, y1));
        let mut out = [0.0f32; 3];
        for k in 0..3 {
            let top = a[k] + (b[k] - a[k]) * tx;
            let bottom = c[k] + (d[k] - c[k]) * tx;
            out[k] = top + (bottom - top) * ty;
        }
        out
    }

    /// Trilinear lookup: bilinear in the two levels around `lod` (0 = finest), blended.
    pub fn sample(&self, uv: [f32; 2], lod: f32) -> [f32; 3] {
        if !(uv[0].is_finite() && uv[1].is_finite()) {
            return [0.0; 3];
        }
        let lod = if lod.is_finite() { lod.clamp(0.0, (self.levels.len() - 1) as f32) } else { 0.0 };
        let l0 = lod.floor() as usize;
        let t = lod - l0 as f32;
        let a = self.bilinear(l0, uv);
        if t <= 0.0 {
            return a;
        }
        let b = self.bilinear(l0 + 1, uv);
        [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
    }
}
