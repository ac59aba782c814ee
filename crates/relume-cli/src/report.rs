//! JSON reports, written like every other output: to a temporary file, then renamed.

use std::path::Path;

use anyhow::Result;
use relume_probe::io;
use serde_json::Value;

/// Writes `value` as pretty JSON to `path`, atomically.
pub fn write_json(path: &Path, value: &Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    io::write_atomically(path, |f| std::io::Write::write_all(f, text.as_bytes()).map_err(|e| e.to_string()))?;
    Ok(())
}

/// Adds `extra` to a report object and shows its warnings on stderr.
pub fn finish(report: &mut Value, extra: serde_json::Map<String, Value>, warnings: &[String]) {
    if let Value::Object(map) = report {
        map.extend(extra);
    }
    for w in warnings {
        eprintln!("relume: warning: {w}");
    }
}
