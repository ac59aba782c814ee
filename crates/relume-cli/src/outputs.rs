//! The outputs of a run, planned before any work: every path is known up front, and none may
//! be one of the run's inputs, even through another spelling of the path.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

/// A path made absolute through its folder, so that `./a.exr` and `a.exr` compare equal.
fn canonical(p: &Path) -> Option<PathBuf> {
    let parent = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.canonicalize().ok()?,
        _ => std::env::current_dir().ok()?,
    };
    Some(parent.join(p.file_name()?))
}

/// Fails when any of `outputs` is one of `inputs`.
pub fn refuse_overwrite(outputs: &[&Path], inputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<Option<PathBuf>> = inputs.iter().map(|p| canonical(p)).collect();
    for output in outputs {
        let out = canonical(output);
        if out.is_some() && inputs.contains(&out) {
            bail!("{}: the output would overwrite an input; choose another output path", output.display());
        }
    }
    Ok(())
}
