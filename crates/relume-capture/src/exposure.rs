//! How much light each photo of a bracket let in: its exposure time, and the aperture and ISO
//! when the camera recorded them.

use std::path::Path;

use relume_probe::{Error, Result};

/// The exposure times, in seconds, that a photo may have: from a tenth of a microsecond, past
/// any electronic shutter, to 11½ days. Outside them the merge's values would leave `f32`'s
/// range, and a time there is a typing slip.
pub const SECONDS: (f64, f64) = (1e-7, 1e6);

/// One photo's exposure settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exposure {
    /// Exposure time in seconds.
    pub seconds: f64,
    /// The f-number N, when known.
    pub f_number: Option<f64>,
    /// The ISO speed, when known.
    pub iso: Option<f64>,
}

impl Exposure {
    /// A time alone.
    pub fn seconds(seconds: f64) -> Exposure {
        Exposure { seconds, f_number: None, iso: None }
    }

    /// t·ISO/N²: the light a photo records per unit of scene radiance, up to a constant of the
    /// camera. `with_settings` is false when some photo of the set lacks its aperture or ISO, so
    /// that all are compared by time alone.
    pub fn relative(&self, with_settings: bool) -> f64 {
        if !with_settings {
            return self.seconds;
        }
        let iso = self.iso.unwrap_or(100.0) / 100.0;
        let n = self.f_number.unwrap_or(1.0);
        self.seconds * iso / (n * n)
    }

    /// Refuses a time that is not a positive, finite number of seconds, or that lies outside
    /// `SECONDS`: no shutter's.
    pub fn check(&self, what: &str) -> Result<()> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(self.seconds) {
            return Err(Error::invalid(
                what,
                format!("exposure time {} s is not a positive time", self.seconds),
            ));
        }
        let (shortest, longest) = SECONDS;
        if !(shortest..=longest).contains(&self.seconds) {
            return Err(Error::invalid(
                what,
                format!("exposure time {:?} s is outside {shortest:e} s to {longest:e} s", self.seconds),
            ));
        }
        if self.f_number.is_some_and(|n| !ok(n)) || self.iso.is_some_and(|i| !ok(i)) {
            return Err(Error::invalid(what, "the f-number and ISO must be positive"));
        }
        Ok(())
    }
}

/// Whether every photo has its aperture and ISO, so that they enter the relative exposure.
pub fn all_have_settings(exposures: &[Exposure]) -> bool {
    exposures.iter().all(|e| e.f_number.is_some() && e.iso.is_some())
}

/// The exposure a photo's EXIF records: `None` when it has no EXIF, or no exposure time in it.
#[cfg(feature = "exif")]
pub fn read_exif(path: &Path) -> Result<Option<Exposure>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, &e))?;
    let mut reader = std::io::BufReader::new(file);
    let exif = match exif::Reader::new().read_from_container(&mut reader) {
        Ok(exif) => exif,
        Err(exif::Error::NotFound(_)) | Err(exif::Error::BlankValue(_)) => return Ok(None),
        Err(exif::Error::Io(e)) => return Err(Error::io(path, &e)),
        Err(e) => {
            return Err(Error::invalid(path.display(), format!("unreadable EXIF: {e}")));
        }
    };
    let number = |tag: exif::Tag| -> Option<f64> {
        let field = exif.get_field(tag, exif::In::PRIMARY)?;
        match &field.value {
            exif::Value::Rational(v) => v.first().filter(|r| r.denom != 0).map(|r| r.to_f64()),
            exif::Value::SRational(v) => v.first().filter(|r| r.denom != 0).map(|r| r.to_f64()),
            other => other.get_uint(0).map(f64::from),
        }
    };
    let Some(seconds) = number(exif::Tag::ExposureTime).filter(|t| *t > 0.0 && t.is_finite()) else {
        return Ok(None);
    };
    let f_number = number(exif::Tag::FNumber).filter(|n| *n > 0.0);
    let iso = number(exif::Tag::PhotographicSensitivity).filter(|i| *i > 0.0);
    Ok(Some(Exposure { seconds, f_number, iso }))
}

/// Without the `exif` feature no photo carries a time: they must be given.
#[cfg(not(feature = "exif"))]
pub fn read_exif(_path: &Path) -> Result<Option<Exposure>> {
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_of_aperture_is_a_stop_of_time() {
        let wide = Exposure { seconds: 0.01, f_number: Some(4.0), iso: Some(100.0) };
        let narrow = Exposure { seconds: 0.02, f_number: Some(4.0 * 2f64.sqrt()), iso: Some(100.0) };
        assert!((wide.relative(true) - narrow.relative(true)).abs() < 1e-12);
        let fast = Exposure { seconds: 0.005, f_number: Some(4.0), iso: Some(200.0) };
        assert!((wide.relative(true) - fast.relative(true)).abs() < 1e-12);
        assert_eq!(wide.relative(false), 0.01);
        assert!(Exposure::seconds(0.0).check("a").is_err() && Exposure::seconds(1.0).check("a").is_ok());
    }
}
