//! A run's stages: one progress bar and one clock. Each stage is timed once, and the timings
//! come back in stage order, with the total, for the report.

use std::time::{Duration, Instant};

use serde::ser::{Serialize, SerializeMap, Serializer};

/// Milliseconds, as reports give them.
pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// A progress bar over named stages and their timings.
pub struct Stages {
    bar: indicatif::ProgressBar,
    start: Instant,
    /// Behind a cell so that a stage's closure may report progress on the same bar.
    timings: std::cell::RefCell<Vec<(&'static str, f64)>>,
}

impl Stages {
    /// A bar of `count` stages, drawn only on a terminal, and the run's clock started.
    pub fn new(count: u64) -> Stages {
        let bar = indicatif::ProgressBar::new(count);
        if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} [{pos}/{len}] {msg} {elapsed}")
        {
            bar.set_style(style);
        }
        bar.enable_steady_tick(Duration::from_millis(100));
        Stages { bar, start: Instant::now(), timings: Default::default() }
    }

    /// Runs stage `name`, showing `message`, and records its time.
    pub fn run<T>(&self, name: &'static str, message: &str, stage: impl FnOnce() -> T) -> T {
        self.bar.set_message(message.to_string());
        let t = Instant::now();
        let out = stage();
        self.timings.borrow_mut().push((name, ms(t.elapsed())));
        self.bar.inc(1);
        out
    }

    /// Shows `message` on the bar without starting a stage (a frame of a long stage).
    pub fn note(&self, message: String) {
        self.bar.set_message(message);
    }

    /// Counts one step of the current stage.
    pub fn step(&self) {
        self.bar.inc(1);
    }

    /// Clears the bar and returns every stage's time and the total.
    pub fn finish(self) -> Timings {
        self.bar.finish_and_clear();
        let mut timings = self.timings.into_inner();
        timings.push(("total", ms(self.start.elapsed())));
        Timings(timings)
    }
}

/// Milliseconds per stage, in stage order, then `total`; serialised as a JSON object.
#[derive(Clone, Debug, Default)]
pub struct Timings(pub Vec<(&'static str, f64)>);

impl Timings {
    /// The time of stage `name`, if it ran.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| *n == name).map(|(_, ms)| *ms)
    }
}

impl Serialize for Timings {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (name, ms) in &self.0 {
            map.serialize_entry(name, ms)?;
        }
        map.end()
    }
}
