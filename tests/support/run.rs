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

/// Writes `mesh` as OBJ, by the test kit's hand-written writer.
pub fn write_obj(path: &Path, mesh: &relume_raster::Mesh) {
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    let uvs: Vec<[f32; 2]> = mesh.uvs.iter().map(|t| t.to_array()).collect();
    let normals: Vec<[f32; 3]> = mesh.normals.iter().map(|n| n.to_array()).collect();
    std::fs::write(path, relume_testkit::files::obj(&positions, &uvs, &normals, &mesh.triangles)).unwrap();
}

/// A report as a snapshot: timings and the scratch folder redacted, floating-point values to
/// three significant digits, so that the schema and the figures the README documents are pinned
/// without pinning the machine's speed.
pub fn redacted(report: &serde_json::Value, dir: &Path) -> String {
    fn walk(v: &serde_json::Value, key: &str, dir: &str) -> serde_json::Value {
        use serde_json::Value;
        let timing =
            key == "timings_ms" || key.ends_with("_ms") || key == "ms" || key.ends_with("_per_normal");
        match v {
            Value::Object(map) if key == "timings_ms" => {
                Value::Object(map.iter().map(|(k, _)| (k.clone(), Value::from("<ms>"))).collect())
            }
            Value::Object(map) => {
                Value::Object(map.iter().map(|(k, v)| (k.clone(), walk(v, k, dir))).collect())
            }
            Value::Array(items) => Value::Array(items.iter().map(|v| walk(v, key, dir)).collect()),
            Value::Number(_) if timing => Value::from("<ms>"),
            // What this machine has and what the run happened to touch.
            Value::Number(_) if key == "peak_bytes" || key == "limit_bytes" => Value::from("<bytes>"),
            Value::Number(n) if n.is_f64() => {
                let f = n.as_f64().unwrap_or(0.0);
                Value::from(if f == 0.0 { "0".to_string() } else { format!("{f:.2e}") })
            }
            Value::String(s) => Value::from(s.replace(dir, "<dir>")),
            other => other.clone(),
        }
    }
    let text = serde_json::to_string_pretty(&walk(report, "", &dir.display().to_string())).unwrap();
    format!("{text}\n")
}

/// A floor and a wall meeting at a right angle, which throw light on each other, as two OBJs in
/// `dir`: `one.obj` with both in one texture (the floor on its left half, the wall on its
/// right) and `two.obj` with a material, and so a texture page, each (`floor`, `wall`), at the
/// same texels per unit of surface. Without normals, so that both are smoothed.
pub fn floor_and_wall(dir: &Path) -> (PathBuf, PathBuf) {
    let corners = "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -1 0 -1\nv 1 0 -1\nv 1 2 -1\nv -1 2 -1\n";
    let one = format!(
        "{corners}vt 0.05 0.1\nvt 0.45 0.1\nvt 0.45 0.9\nvt 0.05 0.9\nvt 0.55 0.1\nvt 0.95 0.1\nvt 0.95 0.9\nvt 0.55 0.9\n\
         f 4/1 3/2 2/3\nf 4/1 2/3 1/4\nf 5/5 6/6 7/7\nf 5/5 7/7 8/8\n"
    );
    let two = format!(
        "{corners}vt 0.1 0.1\nvt 0.9 0.1\nvt 0.9 0.9\nvt 0.1 0.9\n\
         usemtl floor\nf 4/1 3/2 2/3\nf 4/1 2/3 1/4\nusemtl wall\nf 5/1 6/2 7/3\nf 5/1 7/3 8/4\n"
    );
    let (one_obj, two_obj) = (dir.join("one.obj"), dir.join("two.obj"));
    std::fs::write(&one_obj, one).unwrap();
    std::fs::write(&two_obj, two).unwrap();
    (one_obj, two_obj)
}

/// The OBJ `obj` cut in two texture pages at x = 0, written to `out`: its faces whose corners
/// lie at x < 0 on average under `usemtl left`, the rest under `usemtl right`, the texture
/// coordinates as they were.
pub fn cut_at_x(obj: &Path, out: &Path) {
    let text = std::fs::read_to_string(obj).unwrap();
    let xs: Vec<f32> = text
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|v| v.split_whitespace().next().unwrap().parse().unwrap())
        .collect();
    let left = |face: &str| {
        let corners: Vec<usize> =
            face.split_whitespace().map(|c| c.split('/').next().unwrap().parse().unwrap()).collect();
        corners.iter().map(|k| xs[k - 1]).sum::<f32>() < 0.0
    };
    let (faces, rest): (Vec<&str>, Vec<&str>) = text.lines().partition(|l| l.starts_with("f "));
    let (lefts, rights): (Vec<&str>, Vec<&str>) = faces.iter().partition(|f| left(&f[2..]));
    let paged = format!(
        "{}\nusemtl left\n{}\nusemtl right\n{}\n",
        rest.join("\n"),
        lefts.join("\n"),
        rights.join("\n")
    );
    std::fs::write(out, paged).unwrap();
}
