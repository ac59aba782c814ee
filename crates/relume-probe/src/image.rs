//! A linear RGB float image, the one pixel store every probe and texture uses.

use crate::error::{Error, ErrorKind, Result};

/// Linear RGB, row-major, top row first. Alpha is dropped on read: probes have none.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrImage {
    width: usize,
    height: usize,
    pixels: Vec<[f32; 3]>,
}

/// Counts of pixels that cannot be radiance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BadPixels {
    /// Pixels with a NaN channel.
    pub nan: usize,
    /// Pixels with an infinite channel (and no NaN).
    pub inf: usize,
    /// Finite pixels with a negative channel.
    pub negative: usize,
    /// The most negative finite channel value (0 when none is negative).
    pub most_negative: f32,
    /// The first bad pixel in reading order, as `(x, y)`.
    pub first: Option<(usize, usize)>,
}

impl BadPixels {
    /// Total number of bad pixels.
    pub fn total(&self) -> usize {
        self.nan + self.inf + self.negative
    }

    /// The one message every bad-pixel refusal gives: the counts and the first position.
    pub fn error(&self, what: &str) -> Error {
        let at = self.first.map_or(String::new(), |(x, y)| format!(", the first at x={x}, y={y}"));
        Error::new(
            what,
            ErrorKind::BadPixels,
            format!(
                "{} bad pixels ({} NaN, {} Inf, {} negative){at}",
                self.total(),
                self.nan,
                self.inf,
                self.negative
            ),
        )
    }
}

impl HdrImage {
    /// Wraps `pixels`; fails when their count is not `width × height` or a side is zero.
    pub fn new(width: usize, height: usize, pixels: Vec<[f32; 3]>) -> Result<HdrImage> {
        if width == 0 || height == 0 {
            return Err(Error::invalid("image", format!("empty size {width}x{height}")));
        }
        if width.checked_mul(height) != Some(pixels.len()) {
            return Err(Error::invalid(
                "image",
                format!("{}x{} needs {} pixels, got {}", width, height, width * height, pixels.len()),
            ));
        }
        Ok(HdrImage { width, height, pixels })
    }

    /// An image of one colour.
    pub fn filled(width: usize, height: usize, value: [f32; 3]) -> HdrImage {
        HdrImage {
            width: width.max(1),
            height: height.max(1),
            pixels: vec![value; width.max(1) * height.max(1)],
        }
    }

    /// An image whose pixel `(x, y)` is `f(x, y)`.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> HdrImage {
        let (width, height) = (width.max(1), height.max(1));
        let pixels = (0..width * height).map(|i| f(i % width, i / width)).collect();
        HdrImage { width, height, pixels }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// All pixels, row-major, top row first.
    pub fn pixels(&self) -> &[[f32; 3]] {
        &self.pixels
    }
    /// All pixels, mutable.
    pub fn pixels_mut(&mut self) -> &mut [[f32; 3]] {
        &mut self.pixels
    }
    /// Takes the pixel vector out.
    pub fn into_pixels(self) -> Vec<[f32; 3]> {
        self.pixels
    }
    /// The pixel at `(x, y)`; both must be in range.
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        self.pixels[y * self.width + x]
    }
    /// Sets the pixel at `(x, y)`; both must be in range.
    pub fn set(&mut self, x: usize, y: usize, value: [f32; 3]) {
        self.pixels[y * self.width + x] = value;
    }

    /// The rectangle `(x, y, w, h)` as a new image; fails when it leaves the image or is empty.
    pub fn crop(&self, x: usize, y: usize, w: usize, h: usize) -> Result<HdrImage> {
        if w == 0 || h == 0 || x.saturating_add(w) > self.width || y.saturating_add(h) > self.height {
            return Err(Error::invalid(
                "crop",
                format!("{w}x{h} at ({x}, {y}) does not fit inside the {}x{} image", self.width, self.height),
            ));
        }
        let pixels = (y..y + h)
            .flat_map(|row| self.pixels[row * self.width + x..row * self.width + x + w].iter().copied())
            .collect();
        Ok(HdrImage { width: w, height: h, pixels })
    }

    /// The rectangle at fractional `(x, y, w, h)` (pixel edges, the image's top-left corner at
    /// 0), resampled bilinearly to `w × h` rounded: a circle found to a fraction of a pixel
    /// keeps its centre. Whole numbers give [`HdrImage::crop`]'s exact copy.
    pub fn crop_fractional(&self, x: f64, y: f64, w: f64, h: f64) -> Result<HdrImage> {
        let whole = |v: f64| v.fract() == 0.0 && v >= 0.0;
        if [x, y, w, h].iter().all(|v| whole(*v)) {
            return self.crop(x as usize, y as usize, w as usize, h as usize);
        }
        let (ow, oh) = (w.round() as usize, h.round() as usize);
        let fits =
            x >= -0.5 && y >= -0.5 && x + w <= self.width as f64 + 0.5 && y + h <= self.height as f64 + 0.5;
        if ow == 0 || oh == 0 || !fits || ![x, y, w, h].iter().all(|v| v.is_finite()) {
            return Err(Error::invalid(
                "crop",
                format!(
                    "{w:.2}x{h:.2} at ({x:.2}, {y:.2}) does not fit inside the {}x{} image",
                    self.width, self.height
                ),
            ));
        }
        let (sx, sy) = (w / ow as f64, h / oh as f64);
        Ok(HdrImage::from_fn(ow, oh, |i, j| {
            let (px, py) = (x + (i as f64 + 0.5) * sx - 0.5, y + (j as f64 + 0.5) * sy - 0.5);
            self.bilinear(px, py)
        }))
    }

    /// Bilinear at pixel-centre coordinates (pixel (0, 0)'s centre is 0), clamped to the edge.
    fn bilinear(&self, px: f64, py: f64) -> [f32; 3] {
        let fx = px.clamp(0.0, (self.width - 1) as f64);
        let fy = py.clamp(0.0, (self.height - 1) as f64);
        let (x0, y0) = (fx as usize, fy as usize);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (wx, wy) = ((fx - x0 as f64) as f32, (fy - y0 as f64) as f32);
        let (a, b, c, d) = (self.get(x0, y0), self.get(x1, y0), self.get(x0, y1), self.get(x1, y1));
        std::array::from_fn(|k| {
            (a[k] * (1.0 - wx) + b[k] * wx) * (1.0 - wy) + (c[k] * (1.0 - wx) + d[k] * wx) * wy
        })
    }

    /// Counts NaN, infinite and negative pixels.
    pub fn bad_pixels(&self) -> BadPixels {
        let mut report = BadPixels::default();
        // The common case, a clean image, in one parallel pass (NaN fails both comparisons).
        let clean = {
            use crate::par::prelude::*;
            let ok = |c: f32| (0.0..f32::INFINITY).contains(&c);
            self.pixels.par_iter().with_min_len(1 << 14).all(|p| ok(p[0]) & ok(p[1]) & ok(p[2]))
        };
        if clean {
            return report;
        }
        for (i, p) in self.pixels.iter().enumerate() {
            let bad = if p.iter().any(|c| c.is_nan()) {
                report.nan += 1;
                true
            } else if p.iter().any(|c| c.is_infinite()) {
                report.inf += 1;
                true
            } else if p.iter().any(|&c| c < 0.0) {
                report.negative += 1;
                report.most_negative = p.iter().fold(report.most_negative, |m, &c| m.min(c));
                true
            } else {
                false
            };
            if bad && report.first.is_none() {
                report.first = Some((i % self.width, i / self.width));
            }
        }
        report
    }

    /// Fails with the counts and the first position when any pixel is NaN, infinite or negative.
    pub fn check_radiance(&self, what: &str) -> Result<()> {
        let bad = self.bad_pixels();
        bad.first.map_or(Ok(()), |_| Err(bad.error(what)))
    }

    /// Fails with the counts and the first position when any pixel is NaN or infinite;
    /// negative values pass.
    pub fn check_finite(&self, what: &str) -> Result<()> {
        let clean = {
            use crate::par::prelude::*;
            self.pixels.par_iter().with_min_len(1 << 14).all(|p| p.iter().all(|c| c.is_finite()))
        };
        if clean {
            return Ok(());
        }
        let bad = self.bad_pixels();
        let first = self.pixels.iter().position(|p| p.iter().any(|c| !c.is_finite()));
        let finite_only =
            BadPixels { negative: 0, first: first.map(|i| (i % self.width, i / self.width)), ..bad };
        Err(finite_only.error(what))
    }

    /// Sets every NaN, infinite or negative *channel* to 0, keeping the pixel's other channels
    /// (a sun whose blue channel rang negative keeps its red and green); returns how many
    /// channels changed.
    pub fn sanitize(&mut self) -> usize {
        self.replace_channels(|c| !c.is_finite() || c < 0.0)
    }

    /// Sets every negative finite channel to 0; returns how many changed.
    pub fn clamp_negative(&mut self) -> usize {
        self.replace_channels(|c| c < 0.0)
    }

    /// Sets the channels `bad` selects to 0; returns how many.
    fn replace_channels(&mut self, bad: impl Fn(f32) -> bool) -> usize {
        let mut changed = 0;
        for c in self.pixels.iter_mut().flatten() {
            if bad(*c) {
                *c = 0.0;
                changed += 1;
            }
        }
        changed
    }

    /// Multiplies every channel by `s`.
    pub fn scale(&mut self, s: [f32; 3]) {
        for p in &mut self.pixels {
            for c in 0..3 {
                p[c] *= s[c];
            }
        }
    }
}
