//! The clamped-cosine kernel of irradiance in SH, and windows that taper it against ringing.

use std::f64::consts::PI;

/// Â_l, the SH coefficients of the clamped cosine max(0, cos θ) times √(4π/(2l+1)), so that
/// E_lm = Â_l L_lm (Ramamoorthi & Hanrahan 2001, eq. 8–9).
pub fn clamped_cosine(l: usize) -> f64 {
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        _ if l % 2 == 1 => 0.0,
        _ => {
            let half = l / 2;
            let sign = if half % 2 == 1 { 1.0 } else { -1.0 };
            // l! / (2^l (l/2)!²)
            let mut binom = 1.0;
            for k in 1..=half {
                binom *= (half + k) as f64 / (4.0 * k as f64);
            }
            2.0 * PI * sign / ((l + 2) as f64 * (l - 1) as f64) * binom
        }
    }
}

/// A window σ_l that tapers high orders to tame ringing. `order` is the truncation L.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Window {
    /// σ_l = 1.
    #[default]
    None,
    /// σ_l = (1 + cos(π l/(L+1)))/2.
    Hann,
    /// σ_l = sinc(l/(L+1)) = sin(π l/(L+1)) / (π l/(L+1)).
    Lanczos,
    /// σ_l = exp(−2 (l/(L+1))²).
    Gauss,
}

impl Window {
    /// Every window.
    pub const ALL: [Window; 4] = [Window::None, Window::Hann, Window::Lanczos, Window::Gauss];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Window::None => "none",
            Window::Hann => "hann",
            Window::Lanczos => "lanczos",
            Window::Gauss => "gauss",
        }
    }

    /// σ_l for truncation order `order`.
    pub fn weight(self, l: usize, order: usize) -> f64 {
        let t = l as f64 / (order + 1) as f64;
        match self {
            Window::None => 1.0,
            Window::Hann => 0.5 * (1.0 + (PI * t).cos()),
            Window::Lanczos if l == 0 => 1.0,
            Window::Lanczos => (PI * t).sin() / (PI * t),
            Window::Gauss => (-2.0 * t * t).exp(),
        }
    }
}
