//! Running the `relume` binary from the black-box tests.

// Each test binary uses a subset of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary with `args`.
pub fn relume(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_relume")).args(args).output().expect("run relume")
}

/// A fresh, empty folder for one test.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("relume-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A path as `&str`.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// What a run printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failed run: non-zero exit, a message naming `file` and `problem`, and no panic.
pub fn assert_fails(o: &Output, file: &str, problem: &str) {
    let err = stderr(o);
    assert!(!o.status.success(), "expected failure, got success: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(
        err.contains(file) && err.contains(problem),
        "message should name {file:?} and {problem:?}: {err}"
    );
}

/// A JSON file, parsed.
pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Writes `mesh` as OBJ: positions, UVs (v flipped to OBJ's bottom-up), and normals when it has
/// one per vertex.
pub fn write_obj(path: &Path, mesh: &relume_raster::Mesh) {
    use std::fmt::Write as _;
    let mut text = String::new();
    for p in &mesh.positions {
        writeln!(text, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for t in &mesh.uvs {
        writeln!(text, "vt {} {}", t.x, 1.0 - t.y).unwrap();
    }
    let normals = mesh.normals.len() == mesh.positions.len();
    if normals {
        for n in &mesh.normals {
            writeln!(text, "vn {} {} {}", n.x, n.y, n.z).unwrap();
        }
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        if normals {
            writeln!(text, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}").unwrap();
        } else {
            writeln!(text, "f {a}/{a} {b}/{b} {c}/{c}").unwrap();
        }
    }
    std::fs::write(path, text).unwrap();
}
