//! Finds `../shared/data`, the real probes and meshes that tests compare against.
//!
//! Without the folder a test prints a notice and skips; with `RELUME_REQUIRE_DATA=1` (as in CI)
//! a missing folder or file fails the test instead.

use std::path::PathBuf;

/// The path of `rel` under the shared data folder, or `None` (after a printed notice) when the
/// data is absent and not required.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let root = std::env::var_os("RELUME_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    let path = root.join(rel);
    if path.exists() {
        return Some(path);
    }
    let required = std::env::var("RELUME_REQUIRE_DATA").is_ok_and(|v| v == "1");
    assert!(!required, "RELUME_REQUIRE_DATA=1 but {} is missing", path.display());
    eprintln!(
        "notice: skipping, {} is not here (set RELUME_REQUIRE_DATA=1 to make this an error)",
        path.display()
    );
    None
}
