//! The params loader: arbitrary text as a ROS 2 params file and as `-p` values, loaded
//! into every node's parameter struct and validated. Must return `Ok` or an error,
//! never panic.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use vantage_ros::{NodeParams, RosArgs, load_params};

/// One params file per fuzzing process, rewritten for every input.
fn file() -> &'static PathBuf {
    static FILE: OnceLock<PathBuf> = OnceLock::new();
    FILE.get_or_init(|| {
        std::env::temp_dir().join(format!("vantage-fuzz-params-{}.yaml", std::process::id()))
    })
}

fn load<P: NodeParams>(node: &str, args: &RosArgs) -> Option<P> {
    load_params::<P>(node, args).ok()
}

fuzz_target!(|bytes: &[u8]| {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return;
    };
    // The text as a file, and its first line as a `-p name:=value`.
    if std::fs::write(file(), text).is_err() {
        return;
    }
    let mut argv = vec![
        "--ros-args".to_string(),
        "--params-file".into(),
        file().display().to_string(),
    ];
    if let Some(line) = text.lines().next()
        && line.contains(":=")
    {
        argv.extend(["-p".to_string(), line.to_string()]);
    }
    let Ok((_, args)) = RosArgs::parse(argv) else {
        return;
    };
    if let Some(p) = load::<stitcher::StitcherParams>("stitcher", &args) {
        let _ = p.validate();
    }
    if let Some(p) = load::<grasp_synthesizer::GraspSynthesizerParams>("grasp_synthesizer", &args) {
        let _ = p.validate();
    }
    if let Some(p) = load::<camera_sim::CameraSimParams>("camera_sim", &args) {
        let _ = p.validate();
    }
    if let Some(p) = load::<viewpoint_policy::PolicyParams>("viewpoint_policy", &args) {
        let _ = p.validate();
    }
    let _ = vantage_ros::param_origin("stitcher", &args, "stitch.voxel");
});
