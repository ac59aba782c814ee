//! Colour: sRGB transfer, preview tone mapping and RGB primaries.

use glam::{DMat3, DVec3};

/// sRGB-encoded value in [0, 1] to linear.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.040_45 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }
}

/// Linear value to sRGB encoding, clamped to [0, 1].
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    if v <= 0.003_130_8 { v * 12.92 } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

/// How a preview squeezes linear radiance into [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Tonemap {
    /// Clip at 1.
    Clamp,
    /// x / (1 + x), per channel.
    Reinhard,
    /// Narkowicz's fit of the ACES filmic curve.
    #[default]
    Aces,
}

impl Tonemap {
    /// Applies the curve to one linear channel.
    pub fn apply(self, x: f32) -> f32 {
        let x = if x.is_finite() { x.max(0.0) } else { 0.0 };
        match self {
            Tonemap::Clamp => x.min(1.0),
            Tonemap::Reinhard => x / (1.0 + x),
            Tonemap::Aces => ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0),
        }
    }
}

/// CIE xy chromaticities of an RGB space's primaries and white point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chromaticities {
    /// Red primary.
    pub red: [f64; 2],
    /// Green primary.
    pub green: [f64; 2],
    /// Blue primary.
    pub blue: [f64; 2],
    /// White point.
    pub white: [f64; 2],
}

impl Chromaticities {
    /// ITU-R BT.709 primaries with a D65 white: linear sRGB.
    pub const REC709: Chromaticities = Chromaticities {
        red: [0.64, 0.33],
        green: [0.30, 0.60],
        blue: [0.15, 0.06],
        white: [0.3127, 0.3290],
    };

    /// Whether these match Rec.709 within 1e-3 in every coordinate.
    pub fn is_rec709(&self) -> bool {
        let a = [self.red, self.green, self.blue, self.white];
        let b = [Self::REC709.red, Self::REC709.green, Self::REC709.blue, Self::REC709.white];
        a.iter().zip(b.iter()).all(|(p, q)| (p[0] - q[0]).abs() < 1e-3 && (p[1] - q[1]).abs() < 1e-3)
    }

    /// The RGB → XYZ matrix of this space (white maps to Y = 1).
    pub fn rgb_to_xyz(&self) -> Option<DMat3> {
        let xyz = |c: [f64; 2]| DVec3::new(c[0] / c[1], 1.0, (1.0 - c[0] - c[1]) / c[1]);
        if [self.red, self.green, self.blue, self.white].iter().any(|c| c[1].is_nan() || c[1].abs() <= 1e-9) {
            return None;
        }
        let m = DMat3::from_cols(xyz(self.red), xyz(self.green), xyz(self.blue));
        if m.determinant().abs() < 1e-12 {
            return None;
        }
        let s = m.inverse() * xyz(self.white);
        Some(DMat3::from_cols(m.x_axis * s.x, m.y_axis * s.y, m.z_axis * s.z))
    }

    /// The matrix from this space's linear RGB to linear Rec.709, adapting the white point to D65
    /// with the Bradford transform. `None` when the primaries are degenerate.
    pub fn to_rec709_matrix(&self) -> Option<DMat3> {
        let src = self.rgb_to_xyz()?;
        let dst = Self::REC709.rgb_to_xyz()?;
        // Bradford cone response, rows as published.
        let bradford = DMat3::from_cols_array(&[
            0.8951, -0.7502, 0.0389, 0.2664, 1.7135, -0.0685, -0.1614, 0.0367, 1.0296,
        ]);
        let white = |c: [f64; 2]| DVec3::new(c[0] / c[1], 1.0, (1.0 - c[0] - c[1]) / c[1]);
        let ws = bradford * white(self.white);
        let wd = bradford * white(Self::REC709.white);
        let scale = DMat3::from_diagonal(wd / ws);
        let adapt = bradford.inverse() * scale * bradford;
        Some(dst.inverse() * adapt * src)
    }
}
