//! A new user's first run: `vantage evaluate --objects path/to/mesh.obj` from a
//! directory outside the repository (issue 17, "user meshes end to end").

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh, empty directory under the system's temp dir (outside the repository).
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vantage-cli-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// A closed box of `sx x sy x sz` metres standing on z = 0, faces outwards.
fn box_obj(sx: f32, sy: f32, sz: f32) -> String {
    let (x, y) = (sx / 2.0, sy / 2.0);
    let mut s = String::new();
    for (px, py, pz) in [
        (-x, -y, 0.0),
        (x, -y, 0.0),
        (x, y, 0.0),
        (-x, y, 0.0),
        (-x, -y, sz),
        (x, -y, sz),
        (x, y, sz),
        (-x, y, sz),
    ] {
        s.push_str(&format!("v {px} {py} {pz}\n"));
    }
    for f in [
        [1, 3, 2],
        [1, 4, 3],
        [5, 6, 7],
        [5, 7, 8],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 4, 8],
        [3, 8, 7],
        [4, 1, 5],
        [4, 5, 8],
    ] {
        s.push_str(&format!("f {} {} {}\n", f[0], f[1], f[2]));
    }
    s
}

fn vantage(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vantage"))
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

/// The segments of an error line as anyhow's `{:#}` prints it (`a: b: c`), each
/// cause once: a segment printed twice means an error's Display repeated its
/// `#[source]`.
fn repeated_segments(stderr: &str) -> Vec<String> {
    let line = stderr
        .lines()
        .find_map(|l| l.strip_prefix("error: "))
        .unwrap_or_else(|| panic!("no error line in {stderr:?}"));
    let segments: Vec<&str> = line.split(": ").collect();
    let mut repeated: Vec<String> = segments
        .iter()
        .enumerate()
        .filter(|(i, s)| segments[..*i].contains(s))
        .map(|(_, s)| s.to_string())
        .collect();
    repeated.dedup();
    repeated
}

#[test]
fn evaluate_a_mesh_given_by_a_path_outside_the_repository() {
    let dir = temp_dir("user-mesh");
    fs::create_dir_all(dir.join("scans/household")).unwrap();
    fs::write(
        dir.join("scans/household/tea_box.obj"),
        box_obj(0.05, 0.035, 0.09),
    )
    .unwrap();
    let out = vantage(
        &dir,
        &[
            "evaluate",
            "--objects",
            "scans/household/tea_box.obj",
            "--poses",
            "4",
            "--methods",
            "random,heuristic,learned",
            "--out",
            "out",
        ],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let results = dir.join("out");
    for file in [
        "table.md",
        "results.csv",
        "results.json",
        "fig5_success_by_object.svg",
        "steps_tea_box.svg",
        "steps_all.svg",
    ] {
        assert!(results.join(file).is_file(), "{file} missing: {stderr}");
    }
    let table = fs::read_to_string(results.join("table.md")).unwrap();
    assert!(table.contains("| tea_box | learned |"), "{table}");
    assert!(!table.contains("scans/"), "{table}");
    let json: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(results.join("results.json")).unwrap()).unwrap();
    let rows = json["report"]["rows"].as_array().unwrap();
    let objects: Vec<&str> = rows.iter().map(|r| r["object"].as_str().unwrap()).collect();
    assert!(
        objects.iter().all(|o| *o == "tea_box" || *o == "all"),
        "{objects:?}"
    );
    // The spec itself stays in the parameters: it is what replays a start.
    assert_eq!(
        json["report"]["params"]["objects"][0],
        "scans/household/tea_box.obj"
    );
    let models = json["models"].to_string();
    assert!(models.contains("compiled in"), "{models}");
    let svg = fs::read_to_string(results.join("steps_tea_box.svg")).unwrap();
    assert!(svg.contains("tea_box"), "the plot names the object");
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn an_error_prints_each_cause_once() {
    let dir = temp_dir("error-chain");
    let cases: [&[&str]; 3] = [
        &[
            "evaluate",
            "--objects",
            "scans/none.obj",
            "--poses",
            "1",
            "--methods",
            "random",
        ],
        &[
            "evaluate",
            "--objects",
            "drill",
            "--poses",
            "1",
            "--methods",
            "learned",
            "--model",
            "learned=models/none.json",
        ],
        &["episode", "--policy", "models/none.json"],
    ];
    for args in cases {
        let out = vantage(&dir, args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("none."),
            "{args:?}: names the file: {stderr}"
        );
        assert_eq!(
            stderr.matches("os error 2").count(),
            1,
            "{args:?}: {stderr}"
        );
        assert_eq!(
            repeated_segments(&stderr),
            Vec::<String>::new(),
            "{args:?}: {stderr}"
        );
    }
    let _ = fs::remove_dir_all(&dir);
}
