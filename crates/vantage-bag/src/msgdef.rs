//! Message definitions as rosbag2 stores them in an MCAP schema (`ros2msg` encoding).
//!
//! rosbag2 (Jazzy, `rosbag2_cpp::LocalMessageDefinitionSource`) writes the root type's
//! `.msg` file verbatim, then, depth first, each dependency not written yet (the
//! dependencies of one file in sorted order), each preceded by a newline, a line of 80
//! `=` and a `MSG: pkg/Type` line. A dependency is the first word of a line that is
//! neither a primitive type nor a comment, with array brackets removed; a name without a
//! package gets the package of the file it appears in.
//!
//! The `.msg` texts are shipped with this crate: the upstream Jazzy files of the standard
//! packages (copied from the `ros-jazzy-*` wheels) and the project's own
//! `msg_defs/vantage_msgs`. The RIHS01 type hashes (REP 2011) are the ones rosidl
//! generates for those files; the Python interop tests check both against the installed
//! Jazzy packages.

use std::collections::{BTreeSet, HashSet};

use crate::BagError;

/// `(pkg/Type, .msg text)` of every definition this crate knows.
const DEFINITIONS: &[(&str, &str)] = &[
    (
        "builtin_interfaces/Time",
        include_str!("../msg/builtin_interfaces/Time.msg"),
    ),
    (
        "builtin_interfaces/Duration",
        include_str!("../msg/builtin_interfaces/Duration.msg"),
    ),
    (
        "std_msgs/Header",
        include_str!("../msg/std_msgs/Header.msg"),
    ),
    (
        "std_msgs/String",
        include_str!("../msg/std_msgs/String.msg"),
    ),
    (
        "std_msgs/ColorRGBA",
        include_str!("../msg/std_msgs/ColorRGBA.msg"),
    ),
    (
        "geometry_msgs/Point",
        include_str!("../msg/geometry_msgs/Point.msg"),
    ),
    (
        "geometry_msgs/Pose",
        include_str!("../msg/geometry_msgs/Pose.msg"),
    ),
    (
        "geometry_msgs/PoseStamped",
        include_str!("../msg/geometry_msgs/PoseStamped.msg"),
    ),
    (
        "geometry_msgs/Quaternion",
        include_str!("../msg/geometry_msgs/Quaternion.msg"),
    ),
    (
        "geometry_msgs/Transform",
        include_str!("../msg/geometry_msgs/Transform.msg"),
    ),
    (
        "geometry_msgs/TransformStamped",
        include_str!("../msg/geometry_msgs/TransformStamped.msg"),
    ),
    (
        "geometry_msgs/Vector3",
        include_str!("../msg/geometry_msgs/Vector3.msg"),
    ),
    (
        "sensor_msgs/PointCloud2",
        include_str!("../msg/sensor_msgs/PointCloud2.msg"),
    ),
    (
        "sensor_msgs/PointField",
        include_str!("../msg/sensor_msgs/PointField.msg"),
    ),
    (
        "sensor_msgs/JointState",
        include_str!("../msg/sensor_msgs/JointState.msg"),
    ),
    (
        "sensor_msgs/CompressedImage",
        include_str!("../msg/sensor_msgs/CompressedImage.msg"),
    ),
    (
        "tf2_msgs/TFMessage",
        include_str!("../msg/tf2_msgs/TFMessage.msg"),
    ),
    (
        "visualization_msgs/Marker",
        include_str!("../msg/visualization_msgs/Marker.msg"),
    ),
    (
        "visualization_msgs/MarkerArray",
        include_str!("../msg/visualization_msgs/MarkerArray.msg"),
    ),
    (
        "visualization_msgs/MeshFile",
        include_str!("../msg/visualization_msgs/MeshFile.msg"),
    ),
    (
        "visualization_msgs/UVCoordinate",
        include_str!("../msg/visualization_msgs/UVCoordinate.msg"),
    ),
    (
        "rcl_interfaces/Log",
        include_str!("../msg/rcl_interfaces/Log.msg"),
    ),
    (
        "vantage_msgs/Grasp",
        include_str!("../../../msg_defs/vantage_msgs/msg/Grasp.msg"),
    ),
    (
        "vantage_msgs/GraspResult",
        include_str!("../../../msg_defs/vantage_msgs/msg/GraspResult.msg"),
    ),
    (
        "vantage_msgs/ViewsphereStep",
        include_str!("../../../msg_defs/vantage_msgs/msg/ViewsphereStep.msg"),
    ),
];

/// RIHS01 type description hashes of the topic types the recorder knows (rosidl's
/// `share/<pkg>/msg/<Type>.json`, Jazzy).
const TYPE_HASHES: &[(&str, &str)] = &[
    (
        "std_msgs/msg/String",
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        "RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5",
    ),
    (
        "sensor_msgs/msg/JointState",
        "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    ),
    (
        "tf2_msgs/msg/TFMessage",
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    ),
    (
        "visualization_msgs/msg/MarkerArray",
        "RIHS01_86cb8800b6fb05b5eff1abd7a56f62a5641d3ae9a1c29e78e67e704f1d067dcf",
    ),
    (
        "rcl_interfaces/msg/Log",
        "RIHS01_e28ce254ca8abc06abf92773b74602cdbf116ed34fbaf294fb9f81da9f318eac",
    ),
    (
        "vantage_msgs/msg/GraspResult",
        "RIHS01_2777a66d9188afb17f151df073d546a31d42d30216e7a34f5c2fce066e81526d",
    ),
    (
        "vantage_msgs/msg/ViewsphereStep",
        "RIHS01_72342f55708b9684a8aede83ecf981c1b4ee16346b3ba029a2739e427e69cb16",
    ),
    (
        "vantage_msgs/msg/Grasp",
        "RIHS01_c4ebae9dcf56713b72ab0e72eb81f4ac9d9704528670f2adac765332ab11e506",
    ),
];

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string",
];

/// The line rosbag2 puts before each dependency (followed by `MSG: pkg/Type`).
pub const DELIMITER: &str =
    "================================================================================\n";

/// `pkg/msg/Type` or `pkg/Type` -> `(pkg, Type)`.
fn split(type_name: &str) -> Result<(&str, &str), BagError> {
    let parts: Vec<&str> = type_name.split('/').collect();
    let ok_part = |s: &str| {
        s.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    match parts.as_slice() {
        [pkg, "msg", name] | [pkg, name] if ok_part(pkg) && ok_part(name) => Ok((pkg, name)),
        _ => Err(BagError::BadTypeName {
            type_name: type_name.to_string(),
        }),
    }
}

/// The `.msg` text of `pkg/Type` or `pkg/msg/Type`, if this crate ships it.
pub fn msg_text(type_name: &str) -> Option<&'static str> {
    let (pkg, name) = split(type_name).ok()?;
    DEFINITIONS
        .iter()
        .find(|(n, _)| n.split_once('/') == Some((pkg, name)))
        .map(|(_, text)| *text)
}

/// The RIHS01 type hash of `pkg/msg/Type`, if known (empty in the bag otherwise).
pub fn type_hash(type_name: &str) -> Option<&'static str> {
    TYPE_HASHES
        .iter()
        .find(|(n, _)| *n == type_name)
        .map(|(_, h)| *h)
}

/// The message types (`pkg/msg/Type`) with a shipped definition.
pub fn known_types() -> impl Iterator<Item = String> {
    DEFINITIONS.iter().map(|(n, _)| n.replacen('/', "/msg/", 1))
}

/// The dependencies of one `.msg` text, as rosbag2's `MSG_FIELD_TYPE_REGEX` finds them:
/// `pkg/Type` names, sorted, without duplicates.
pub fn dependencies(text: &str, package: &str) -> BTreeSet<String> {
    let mut deps = BTreeSet::new();
    for line in text.split('\n') {
        let line = line.trim_start();
        let end = line
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '/'))
            .unwrap_or(line.len());
        let word = &line[..end];
        let mut rest = &line[end..];
        if word.is_empty() {
            continue;
        }
        if let Some(after) = rest.strip_prefix('[') {
            match after.find(']') {
                Some(close) => rest = &after[close + 1..],
                None => continue,
            }
        }
        // The regex needs whitespace after the type; the line's own newline counts.
        if !(rest.starts_with(char::is_whitespace) || rest.is_empty()) {
            continue;
        }
        if PRIMITIVES.contains(&word) {
            continue;
        }
        if word.contains('/') {
            deps.insert(word.to_string());
        } else {
            deps.insert(format!("{package}/{word}"));
        }
    }
    deps
}

/// The full `ros2msg` schema text of `type_name` (`pkg/msg/Type`), byte for byte as
/// rosbag2 (Jazzy) writes it.
///
/// ```
/// let text = vantage_bag::msgdef::full_definition("tf2_msgs/msg/TFMessage").unwrap();
/// assert!(text.starts_with("geometry_msgs/TransformStamped[] transforms\n"));
/// assert!(text.contains("\nMSG: geometry_msgs/TransformStamped\n"));
/// assert!(text.contains("\nMSG: builtin_interfaces/Time\n"));
/// ```
pub fn full_definition(type_name: &str) -> Result<String, BagError> {
    let (pkg, name) = split(type_name)?;
    let root = format!("{pkg}/{name}");
    let mut seen = HashSet::new();
    let mut out = String::new();
    append(&root, type_name, &mut seen, &mut out, 32)?;
    Ok(out)
}

fn append(
    name: &str,
    root: &str,
    seen: &mut HashSet<String>,
    out: &mut String,
    depth: u32,
) -> Result<(), BagError> {
    if depth == 0 {
        return Err(BagError::DefinitionTooDeep {
            type_name: root.to_string(),
        });
    }
    let text = msg_text(name).ok_or_else(|| BagError::UnknownDefinition {
        type_name: name.to_string(),
        root: root.to_string(),
    })?;
    out.push_str(text);
    let package = name.split('/').next().unwrap_or_default();
    for dep in dependencies(text, package) {
        if seen.insert(dep.clone()) {
            out.push('\n');
            out.push_str(DELIMITER);
            out.push_str("MSG: ");
            out.push_str(&dep);
            out.push('\n');
            append(&dep, root, seen, out, depth - 1)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dependencies_follow_rosbag2_rules() {
        let deps = dependencies(
            "# comment Foo bar\nstd_msgs/Header header\nPointField[] fields\nuint8 N=0\n  float64[3] x\nstring<=5 s\n",
            "sensor_msgs",
        );
        let want: BTreeSet<String> = ["sensor_msgs/PointField", "std_msgs/Header"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(deps, want);
    }

    #[test]
    fn every_dependency_of_every_shipped_type_resolves() {
        for t in known_types() {
            let text = full_definition(&t).unwrap_or_else(|e| panic!("{t}: {e}"));
            let root = msg_text(&t).unwrap();
            assert!(text.starts_with(root), "{t}");
            // Each dependency appears exactly once.
            let blocks: Vec<&str> = text.split(DELIMITER).skip(1).collect();
            let names: Vec<&str> = blocks
                .iter()
                .map(|b| b.lines().next().unwrap().trim_start_matches("MSG: "))
                .collect();
            let unique: HashSet<&&str> = names.iter().collect();
            assert_eq!(unique.len(), names.len(), "{t}: {names:?}");
        }
    }

    #[test]
    fn grasp_result_layout_is_depth_first_and_sorted() {
        let text = full_definition("vantage_msgs/msg/GraspResult").unwrap();
        let names: Vec<&str> = text
            .split(DELIMITER)
            .skip(1)
            .map(|b| b.lines().next().unwrap().trim_start_matches("MSG: "))
            .collect();
        // Root deps sorted: std_msgs/Header < vantage_msgs/Grasp; Header pulls Time; Grasp
        // pulls geometry_msgs/{Point, PoseStamped (-> Pose -> Quaternion), Vector3}.
        assert_eq!(
            names,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "vantage_msgs/Grasp",
                "geometry_msgs/Point",
                "geometry_msgs/PoseStamped",
                "geometry_msgs/Pose",
                "geometry_msgs/Quaternion",
                "geometry_msgs/Vector3",
            ]
        );
    }

    #[test]
    fn bad_and_unknown_types_are_errors() {
        assert!(matches!(
            full_definition("nope"),
            Err(BagError::BadTypeName { .. })
        ));
        assert!(matches!(
            full_definition("foo_msgs/msg/Bar"),
            Err(BagError::UnknownDefinition { .. })
        ));
        assert_eq!(type_hash("foo_msgs/msg/Bar"), None);
        assert!(type_hash("tf2_msgs/msg/TFMessage").is_some_and(|h| h.starts_with("RIHS01_")));
    }
}
