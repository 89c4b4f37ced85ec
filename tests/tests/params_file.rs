//! `params/vantage.yaml` holds every node's defaults: it loads into each node's typed
//! parameters (unknown keys and wrong types are errors) and equals `Default`; its
//! comments describe every parameter, and the parameter rules name only real keys.

use std::fmt::Debug;
use std::path::PathBuf;

use serde::Serialize;
use vantage_ros::params::flatten;
use vantage_ros::{NodeParams, RosArgs, ServedParams, load_params};

fn params_file() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../params/vantage.yaml")
}

fn check<P: ServedParams + PartialEq + Debug + Serialize>(node: &str) {
    check_defaults::<P>(node);
    let names: Vec<String> = flatten(&serde_yaml::to_value(P::default()).unwrap())
        .unwrap()
        .into_iter()
        .map(|(name, _)| name)
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let schema = P::schema();
    let undescribed: Vec<&&str> = names
        .iter()
        .filter(|n| schema.description(n).is_empty())
        .collect();
    assert!(
        undescribed.is_empty(),
        "{node}: no description (a `# ...` comment after the key) in params/vantage.yaml for {undescribed:?}"
    );
    assert_eq!(
        schema.unknown_keys(&names),
        Vec::<&str>::new(),
        "{node}: described or constrained keys that are not parameters"
    );
    if let Err(e) = P::default().check() {
        panic!("{node}: the defaults fail the parameter services' check: {e}");
    }
}

fn check_defaults<P: NodeParams + PartialEq + Debug + Serialize>(node: &str) {
    let argv = ["--ros-args", "--params-file"]
        .into_iter()
        .map(String::from)
        .chain([params_file().display().to_string()]);
    let (_, args) = RosArgs::parse(argv).expect("valid ROS args");
    let loaded: P = load_params(node, &args)
        .unwrap_or_else(|e| panic!("{node}: params/vantage.yaml does not load: {e}"));
    let defaults = P::default();
    assert_eq!(
        loaded,
        defaults,
        "{node}: params/vantage.yaml differs from the defaults, which are:\n{}",
        serde_yaml::to_string(&defaults).unwrap_or_default()
    );
}

#[test]
fn camera_sim_defaults() {
    check::<camera_sim::CameraSimParams>("camera_sim");
}

#[test]
fn stitcher_defaults() {
    check::<stitcher::StitcherParams>("stitcher");
}

#[test]
fn grasp_synthesizer_defaults() {
    check::<grasp_synthesizer::GraspSynthesizerParams>("grasp_synthesizer");
}

#[test]
fn viewpoint_policy_defaults() {
    check::<viewpoint_policy::PolicyParams>("viewpoint_policy");
}

#[test]
fn arm_commander_defaults() {
    check::<arm_commander::ArmCommanderParams>("arm_commander");
}

#[test]
fn a_wrong_key_names_the_file_and_the_key() {
    let dir = std::env::temp_dir().join(format!("vantage-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("bad.yaml");
    std::fs::write(
        &file,
        "stitcher:\n  ros__parameters:\n    stitch:\n      voxl: 0.01\n",
    )
    .unwrap();
    let argv = ["--ros-args", "--params-file"]
        .into_iter()
        .map(String::from)
        .chain([file.display().to_string()]);
    let (_, args) = RosArgs::parse(argv).unwrap();
    let e = load_params::<stitcher::StitcherParams>("stitcher", &args)
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.yaml") && e.contains("stitch.voxl"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
