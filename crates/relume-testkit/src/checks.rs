//! Relative errors of an image against a reference, and the checks that bound them.

/// The per-pixel, per-channel relative errors |a − r| / max(r, floor) of an image against a
/// reference, sorted. The floor is 1% of the reference's mean per channel, so that black
/// reference pixels do not turn noise into infinite error.
#[derive(Clone, Debug)]
pub struct RelErrors {
    sorted: Vec<f64>,
    /// Pixels counted.
    pub pixels: usize,
}

/// Which statistic of the errors a check bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Metric {
    /// The mean.
    Mean,
    /// A percentile in [0, 100], nearest rank.
    Percentile(f64),
    /// The largest.
    Max,
}

/// One bound on one statistic, with where the bound came from.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The statistic.
    pub metric: Metric,
    /// It must be at most this.
    pub below: f64,
    /// Where the bound came from: a measurement, a published figure, an issue's bar.
    pub why: String,
}

impl Check {
    /// A bound on the mean.
    pub fn mean(below: f64, why: &str) -> Check {
        Check { metric: Metric::Mean, below, why: why.into() }
    }
    /// A bound on a percentile.
    pub fn percentile(p: f64, below: f64, why: &str) -> Check {
        Check { metric: Metric::Percentile(p), below, why: why.into() }
    }
    /// A bound on the maximum.
    pub fn max(below: f64, why: &str) -> Check {
        Check { metric: Metric::Max, below, why: why.into() }
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Metric::Mean => write!(f, "mean relative"),
            Metric::Percentile(p) => write!(f, "p{p} relative"),
            Metric::Max => write!(f, "max relative"),
        }
    }
}

impl RelErrors {
    /// The errors of `actual` against `reference` over the pixels `mask` keeps (all without one).
    /// Panics when the sizes differ: a test that compares images of different sizes is broken.
    pub fn of(actual: &[[f32; 3]], reference: &[[f32; 3]], mask: Option<&[bool]>) -> RelErrors {
        assert_eq!(actual.len(), reference.len(), "actual and reference differ in size");
        let keep = |i: usize| mask.is_none_or(|m| m[i]);
        let counted: Vec<usize> = (0..reference.len()).filter(|&i| keep(i)).collect();
        let mut floor = [0.0f64; 3];
        for &i in &counted {
            for c in 0..3 {
                floor[c] += reference[i][c] as f64;
            }
        }
        let floor = floor.map(|s| (0.01 * s / counted.len().max(1) as f64).max(1e-9));
        let mut sorted = Vec::with_capacity(3 * counted.len());
        for &i in &counted {
            for c in 0..3 {
                let (a, r) = (actual[i][c] as f64, reference[i][c] as f64);
                let rel = (a - r).abs() / r.max(floor[c]);
                sorted.push(if rel.is_finite() { rel } else { f64::INFINITY });
            }
        }
        sorted.sort_by(f64::total_cmp);
        RelErrors { sorted, pixels: counted.len() }
    }

    /// From errors already computed, in any order.
    pub fn from_values(mut values: Vec<f64>) -> RelErrors {
        values.sort_by(f64::total_cmp);
        RelErrors { pixels: values.len(), sorted: values }
    }

    /// The value of `metric`; 0 with no errors.
    pub fn get(&self, metric: Metric) -> f64 {
        if self.sorted.is_empty() {
            return 0.0;
        }
        match metric {
            Metric::Mean => self.sorted.iter().sum::<f64>() / self.sorted.len() as f64,
            Metric::Percentile(p) => {
                let k = ((self.sorted.len() - 1) as f64 * p.clamp(0.0, 100.0) / 100.0).round() as usize;
                self.sorted[k]
            }
            Metric::Max => self.sorted[self.sorted.len() - 1],
        }
    }

    /// The root mean square.
    pub fn rms(&self) -> f64 {
        (self.sorted.iter().map(|e| e * e).sum::<f64>() / self.sorted.len().max(1) as f64).sqrt()
    }

    /// The mean.
    pub fn mean(&self) -> f64 {
        self.get(Metric::Mean)
    }

    /// A percentile in [0, 100].
    pub fn percentile(&self, p: f64) -> f64 {
        self.get(Metric::Percentile(p))
    }

    /// The largest.
    pub fn max(&self) -> f64 {
        self.get(Metric::Max)
    }

    /// Each check's value and whether it passes, in order. An empty list is itself a failure,
    /// reported as `Err`: a comparison that bounds nothing checks nothing.
    pub fn evaluate(&self, checks: &[Check]) -> Result<Vec<(Check, f64, bool)>, String> {
        if checks.is_empty() {
            return Err("no checks: a comparison must bound at least one statistic".into());
        }
        if self.sorted.is_empty() {
            return Err("no pixel to compare".into());
        }
        Ok(checks.iter().map(|c| (c.clone(), self.get(c.metric), self.get(c.metric) <= c.below)).collect())
    }

    /// Panics, naming `what`, each failed check and where its bound came from, unless every
    /// check passes.
    pub fn check(&self, what: &str, checks: &[Check]) {
        let results = self.evaluate(checks).unwrap_or_else(|e| panic!("{what}: {e}"));
        let failed: Vec<String> = results
            .iter()
            .filter(|(_, _, pass)| !pass)
            .map(|(c, v, _)| format!("{} {v:.5} > {} ({})", c.metric, c.below, c.why))
            .collect();
        assert!(failed.is_empty(), "{what}: {}", failed.join("; "));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_known_errors() {
        let reference = [[1.0f32; 3], [2.0; 3], [4.0; 3], [0.0; 3]];
        let actual = [[1.1f32; 3], [2.0; 3], [4.0; 3], [0.0; 3]];
        let e = RelErrors::of(&actual, &reference, Some(&[true, true, true, false]));
        assert_eq!(e.pixels, 3);
        assert!((e.max() - 0.1).abs() < 1e-6 && (e.mean() - 0.1 / 3.0).abs() < 1e-6);
        assert_eq!(e.percentile(0.0), 0.0);
        // A black reference pixel is measured against the 1% floor, not divided by zero.
        let e = RelErrors::of(&[[0.01f32; 3]], &[[0.0f32; 3]], None);
        assert!(e.max().is_finite());
    }

    #[test]
    fn an_empty_list_of_checks_fails_and_a_broken_bound_names_its_source() {
        let e = RelErrors::of(&[[1.5f32; 3]], &[[1.0f32; 3]], None);
        assert!(e.evaluate(&[]).is_err());
        let r = std::panic::catch_unwind(|| e.check("x", &[Check::max(0.1, "the issue's bar")]));
        let message = *r.unwrap_err().downcast::<String>().unwrap();
        assert!(message.contains("the issue's bar") && message.contains("0.50000"), "{message}");
    }
}
