//! Triangle setup shared by the UV-space and camera-space rasterisers: vertices snapped to a
//! fixed-point grid, exact integer edge functions, and the top-left fill rule.

/// Sub-pixel bits: vertices snap to 1/256 of a pixel.
pub const SUBPIXEL_BITS: u32 = 8;
pub(crate) const ONE: i64 = 1 << SUBPIXEL_BITS;

/// A triangle ready to rasterise. Coordinates are in 1/256 pixel, x right, y down, wound so
/// that its doubled area is positive.
#[derive(Clone, Copy, Debug)]
pub struct Setup {
    v: [[i64; 2]; 3],
    /// Which of the input corners each wound corner is (the winding may swap two).
    pub order: [usize; 3],
    /// Doubled area in fixed-point units squared.
    pub area2: i64,
    /// Pixel bounding box, inclusive, clamped to the image.
    pub bbox: [usize; 4],
}

/// Snaps a pixel coordinate to the fixed-point grid.
fn snap(v: f32) -> i64 {
    (v as f64 * ONE as f64).round() as i64
}

impl Setup {
    /// Sets up the triangle with pixel-space corners `p` on a `width × height` image. `None` for
    /// a triangle with zero area (after snapping), non-finite corners, or no pixel inside.
    pub fn new(p: [[f32; 2]; 3], width: usize, height: usize) -> Option<Setup> {
        let limit = (1u64 << 40) as f32;
        if p.iter().flatten().any(|c| !c.is_finite() || c.abs() > limit) {
            return None;
        }
        let mut v = p.map(|q| [snap(q[0]), snap(q[1])]);
        let mut order = [0, 1, 2];
        let mut area2 = cross(v[0], v[1], v[2]);
        if area2 == 0 {
            return None;
        }
        if area2 < 0 {
            v.swap(1, 2);
            order.swap(1, 2);
            area2 = -area2;
        }
        let min_x = v.iter().map(|q| q[0]).min()?;
        let max_x = v.iter().map(|q| q[0]).max()?;
        let min_y = v.iter().map(|q| q[1]).min()?;
        let max_y = v.iter().map(|q| q[1]).max()?;
        // Pixels whose sample points could lie inside: [floor(min − ½), ceil(max − ½)].
        let lo = |m: i64| ((m - ONE / 2).div_euclid(ONE)).max(0);
        let hi = |m: i64, n: usize| ((m - ONE / 2 + ONE - 1).div_euclid(ONE)).min(n as i64 - 1);
        let bbox = [lo(min_x), lo(min_y), hi(max_x, width), hi(max_y, height)];
        if bbox[0] > bbox[2] || bbox[1] > bbox[3] {
            return None;
        }
        Some(Setup { v, order, area2, bbox: bbox.map(|b| b as usize) })
    }

    /// The three edge functions at a point, as an [`Edges`] that steps them incrementally.
    pub fn edges_at(&self, sx: i64, sy: i64) -> Edges {
        let mut e = [0i64; 3];
        let mut dx = [0i64; 3];
        let mut dy = [0i64; 3];
        let mut bias = [0i64; 3];
        for k in 0..3 {
            let (a, b) = (self.v[(k + 1) % 3], self.v[(k + 2) % 3]);
            e[k] = cross(a, b, [sx, sy]);
            // cross(a, b, p) = (b − a)ₓ (p − a)ᵧ − (b − a)ᵧ (p − a)ₓ is linear in p.
            dx[k] = -(b[1] - a[1]);
            dy[k] = b[0] - a[0];
            // Inclusion is e > 0, or e ≥ 0 on a top-left edge: e + bias > 0 with bias 1 or 0.
            bias[k] = i64::from(top_left(a, b));
        }
        Edges { e, dx, dy, bias }
    }
}

/// A sample position in 1/256 pixel: pixel (x, y) plus the offset (ox, oy) in 1/256.
pub fn sample_point(x: usize, y: usize, ox: i64, oy: i64) -> (i64, i64) {
    (x as i64 * ONE + ox, y as i64 * ONE + oy)
}

/// The pixel centre's offset in 1/256 pixel.
pub const CENTRE: i64 = ONE / 2;

/// Doubled signed area of (a, b, p): positive when p is on the inner side of a → b.
fn cross(a: [i64; 2], b: [i64; 2], p: [i64; 2]) -> i64 {
    (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])
}

/// With y down and positive winding, a top edge runs in +x along a row and a left edge runs
/// upward; points exactly on those edges belong to the triangle. A shared edge appears in its
/// two triangles with opposite directions, so exactly one of them takes it.
fn top_left(a: [i64; 2], b: [i64; 2]) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    dy < 0 || (dy == 0 && dx > 0)
}

/// Edge functions at a point, stepped by whole fixed-point units along x and y.
#[derive(Clone, Copy, Debug)]
pub struct Edges {
    e: [i64; 3],
    dx: [i64; 3],
    dy: [i64; 3],
    bias: [i64; 3],
}

impl Edges {
    /// Whether the point is inside under the top-left rule.
    #[inline]
    pub fn inside(&self) -> bool {
        (self.e[0] + self.bias[0] > 0) & (self.e[1] + self.bias[1] > 0) & (self.e[2] + self.bias[2] > 0)
    }

    /// Whether the point is strictly inside, off every edge.
    #[inline]
    pub fn strictly_inside(&self) -> bool {
        (self.e[0] > 0) & (self.e[1] > 0) & (self.e[2] > 0)
    }

    /// Barycentrics of the input corners at this point, for a triangle set up as `setup`.
    #[inline]
    pub fn barycentrics(&self, setup: &Setup) -> [f32; 3] {
        let inv = 1.0 / setup.area2 as f64;
        let mut out = [0.0f32; 3];
        for k in 0..3 {
            out[setup.order[k]] = (self.e[k] as f64 * inv) as f32;
        }
        out
    }

    /// How many of the s × s points `step` apart, starting `step/2` from this point, are inside:
    /// the coverage samples of a texel whose corner this is. Additions only.
    #[inline]
    pub fn count_inside(&self, s: usize, step: i64) -> u16 {
        let mut row = self.offset(step / 2, step / 2);
        let (sx, sy) = (self.dx.map(|d| d * step), self.dy.map(|d| d * step));
        let mut hits = 0u16;
        for _ in 0..s {
            let mut e = row.e;
            for _ in 0..s {
                let inside =
                    (e[0] + self.bias[0] > 0) & (e[1] + self.bias[1] > 0) & (e[2] + self.bias[2] > 0);
                hits += u16::from(inside);
                for k in 0..3 {
                    e[k] += sx[k];
                }
            }
            for k in 0..3 {
                row.e[k] += sy[k];
            }
        }
        hits
    }

    /// The edge functions `ox` fixed-point units to the right and `oy` down.
    #[inline]
    pub fn offset(&self, ox: i64, oy: i64) -> Edges {
        let mut out = *self;
        for k in 0..3 {
            out.e[k] += self.dx[k] * ox + self.dy[k] * oy;
        }
        out
    }
}
