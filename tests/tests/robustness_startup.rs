//! Start-up with bad configuration: a broken URDF (bad XML, no camera frame, a joint
//! chain that does not reach the camera), a missing or malformed params file, unknown
//! parameters and out-of-range values. Each stops the node within seconds with a
//! non-zero exit and ONE stderr line naming the file (or `-p`), the key and the problem.

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use vantage_integration_tests::{release_bin, workspace};

/// Every node here fails before discovery matters; the domain only keeps it private.
const DOMAIN: u16 = 61;

/// Runs node `name` with `--ros-args ros_args` until it exits (at most 20 s); returns
/// its exit code and stderr.
fn run_to_exit(name: &str, ros_args: &[&str]) -> (Option<i32>, String) {
    let bin = release_bin(name).unwrap();
    let mut child = Command::new(&bin)
        .arg("--ros-args")
        .args(ros_args)
        .current_dir(workspace())
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "{name} {ros_args:?} still runs after 20 s; stderr:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A file of the test's own directory.
fn file(name: &str, text: &str) -> PathBuf {
    let dir = workspace()
        .join("out/test-logs")
        .join(format!("robustness_startup-{DOMAIN}"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Asserts the node stopped with exit code 1 and exactly one stderr line holding every
/// `needle`.
fn assert_one_line(case: &str, (code, stderr): (Option<i32>, String), needles: &[&str]) {
    assert_eq!(code, Some(1), "{case}: exit code; stderr:\n{stderr}");
    let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{case}: want one line, got:\n{stderr}");
    for n in needles {
        assert!(
            lines[0].contains(n),
            "{case}: {n:?} missing from {:?}",
            lines[0]
        );
    }
    println!("{case}: {}", lines[0]);
}

fn params(node: &str, body: &str) -> PathBuf {
    file(
        &format!("{node}-{}.yaml", body.len()),
        &format!("{node}:\n  ros__parameters:\n{body}"),
    )
}

#[test]
fn broken_urdfs_stop_the_nodes_that_load_them() {
    let urdf = vantage_sim::robot::DEFAULT_URDF;
    let bad_xml = file("bad_xml.urdf", "<robot name=\"arm\"><link name=\"world\">");
    let no_camera = file(
        "no_camera.urdf",
        &urdf.replace("camera_depth_optical_frame", "depth_frame"),
    );
    let detached = urdf.replace(
        "<joint name=\"tool0-camera_link\" type=\"fixed\">\n    <parent link=\"tool0\"/>",
        "<link name=\"camera_mount\"/>\n  <joint name=\"tool0-camera_link\" type=\"fixed\">\n    <parent link=\"camera_mount\"/>",
    );
    assert_ne!(
        detached, urdf,
        "the camera joint of the URDF changed: update this test"
    );
    let detached = file("detached_camera.urdf", &detached);
    let cases = [
        (&bad_xml, "invalid URDF"),
        (
            &no_camera,
            "URDF has no link named \"camera_depth_optical_frame\"",
        ),
        (&detached, "reaches root \"camera_mount\", not \"world\""),
    ];
    for node in ["camera_sim", "viewpoint_policy"] {
        for (path, problem) in &cases {
            let arg = format!("urdf:={}", path.display());
            let path = path.display().to_string();
            assert_one_line(
                &format!("{node} {path}"),
                run_to_exit(node, &["-p", &arg]),
                &[
                    "[FATAL]",
                    node,
                    "-p urdf:=",
                    "parameter \"urdf\"",
                    &path,
                    problem,
                ],
            );
        }
    }
}

#[test]
fn bad_params_files_stop_the_node_naming_file_and_key() {
    let missing = workspace().join("out/no_such_params.yaml");
    let missing = missing.display().to_string();
    assert_one_line(
        "missing file",
        run_to_exit("stitcher", &["--params-file", &missing]),
        &["[FATAL] stitcher", &missing, "No such file"],
    );
    let malformed = file(
        "malformed.yaml",
        "stitcher:\n  ros__parameters:\n    voxel: [0.1\n",
    );
    let path = malformed.display().to_string();
    assert_one_line(
        "malformed YAML",
        run_to_exit("stitcher", &["--params-file", &path]),
        &["[FATAL] stitcher", &path, "line"],
    );
    let unknown = params("grasp_synthesizer", "    grasp:\n      openning: 0.08\n");
    let path = unknown.display().to_string();
    assert_one_line(
        "unknown key",
        run_to_exit("grasp_synthesizer", &["--params-file", &path]),
        &[
            "[FATAL] grasp_synthesizer",
            &path,
            "unknown parameter \"grasp.openning\"",
        ],
    );
    let wrong_type = params("camera_sim", "    seed: three\n");
    let path = wrong_type.display().to_string();
    assert_one_line(
        "wrong type",
        run_to_exit("camera_sim", &["--params-file", &path]),
        &[
            "[FATAL] camera_sim",
            &path,
            "\"seed\"",
            "expects an integer",
        ],
    );
}

#[test]
fn out_of_range_values_stop_the_node_naming_file_and_key() {
    let cases: [(&str, &str, &str, &str); 7] = [
        (
            "stitcher",
            "    stitch:\n      voxel: -0.0075\n",
            "stitch.voxel",
            "> 0",
        ),
        ("stitcher", "    tf_wait_s: -1.0\n", "tf_wait_s", ">= 0"),
        (
            "viewpoint_policy",
            "    episode:\n      step_deg: 0.0\n",
            "episode.step_deg",
            "(0, 180)",
        ),
        (
            "viewpoint_policy",
            "    episode:\n      step_deg: 180.0\n",
            "episode.step_deg",
            "(0, 180)",
        ),
        (
            "grasp_synthesizer",
            "    grasp:\n      opening: 0.0\n",
            "grasp.opening",
            "> 0",
        ),
        (
            "grasp_synthesizer",
            "    grasp:\n      opening: -0.02\n",
            "grasp.opening",
            "> 0",
        ),
        (
            "camera_sim",
            "    grasp:\n      opening: -0.08\n",
            "grasp.opening",
            "> 0",
        ),
    ];
    for (i, (node, body, key, problem)) in cases.iter().enumerate() {
        let path = file(
            &format!("range-{i}.yaml"),
            &format!("{node}:\n  ros__parameters:\n{body}"),
        );
        let path = path.display().to_string();
        // Every other node's defaults in the same file stay valid.
        let defaults = workspace()
            .join("params/vantage.yaml")
            .display()
            .to_string();
        assert_one_line(
            &format!("{node} {key}"),
            run_to_exit(node, &["--params-file", &defaults, "--params-file", &path]),
            &[
                "[FATAL]",
                node,
                &format!("params file {path}"),
                &format!("\"{key}\""),
                problem,
            ],
        );
    }
    // The same value from -p names the -p.
    assert_one_line(
        "-p step_deg",
        run_to_exit("viewpoint_policy", &["-p", "episode.step_deg:=180.0"]),
        &[
            "-p episode.step_deg:=180.0",
            "\"episode.step_deg\" = 180",
            "(0, 180)",
        ],
    );
}
