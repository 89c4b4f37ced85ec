//! The Rust types match their ROS interface definitions field for field.
//!
//! `vantage_msgs` types are checked against the project's own `msg_defs/vantage_msgs`
//! files; the standard types against their upstream Jazzy definitions, copied below
//! (comments and constants stripped; the parser handles them in the project files).
//! The serde field order of each type is checked against its descriptor, and the kind
//! of each serialized value against the descriptor's type.

use std::path::{Path, PathBuf};

use serde_yaml::Value;
use vantage_msgs::{
    RosAction, RosService, RosType, builtin_interfaces as bi, control_msgs as cm,
    geometry_msgs as gm, sensor_msgs as sm, trajectory_msgs as tm,
};
use vantage_msgs::{std_msgs, std_srvs, tf2_msgs, vantage_msgs as vm, visualization_msgs as viz};

/// A parsed field: name and fully qualified type (`std_msgs/Header`, `float64[]`).
type Field = (String, String);

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string", "wstring",
];

/// Parses the fields of one `.msg` section (constants and comments skipped). Types without
/// a package are qualified with `package`; `Header` is `std_msgs/Header` as in rosidl.
fn parse_msg(text: &str, package: &str) -> Result<Vec<Field>, String> {
    let mut fields = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or_default().trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(rest)) = (parts.next(), parts.next()) else {
            return Err(format!("line {}: expected `type name`: {raw:?}", i + 1));
        };
        // A constant is `type NAME=value` (spaces allowed around `=`); a default value is
        // `type name value`.
        if line[ty.len()..].contains('=') {
            continue;
        }
        let rest = rest.to_string();
        let (base, array) = match ty.find('[') {
            Some(k) => (&ty[..k], &ty[k..]),
            None => (ty, ""),
        };
        let base = if PRIMITIVES.contains(&base) || base.contains('/') {
            base.to_string()
        } else if base == "Header" {
            "std_msgs/Header".to_string()
        } else {
            format!("{package}/{base}")
        };
        fields.push((rest, format!("{base}{array}")));
    }
    if fields.is_empty() {
        // rosidl's placeholder for empty messages.
        fields.push(("structure_needs_at_least_one_member".into(), "uint8".into()));
    }
    Ok(fields)
}

fn descriptor<T: RosType>() -> Vec<Field> {
    T::FIELDS
        .iter()
        .map(|(n, t)| ((*n).to_string(), (*t).to_string()))
        .collect()
}

/// Checks the serde field order and value kinds of `T::default()` against `T::FIELDS`,
/// recursing into nested messages through `lookup`.
fn check_serde_layout<T: RosType>() {
    let value = serde_yaml::to_value(T::default()).expect("serializes");
    check_value(T::TYPE_NAME, T::FIELDS, &value);
}

fn check_value(type_name: &str, fields: &[(&str, &str)], value: &Value) {
    let Value::Mapping(map) = value else {
        panic!("{type_name}: not serialized as a struct: {value:?}")
    };
    let keys: Vec<&str> = map
        .keys()
        .map(|k| k.as_str().unwrap_or("<non-string>"))
        .collect();
    let names: Vec<&str> = fields.iter().map(|(n, _)| *n).collect();
    assert_eq!(
        keys, names,
        "{type_name}: serde field order differs from FIELDS"
    );
    for ((name, ty), v) in fields.iter().zip(map.values()) {
        check_kind(type_name, name, ty, v);
    }
}

fn check_kind(type_name: &str, name: &str, ty: &str, v: &Value) {
    let ok = if let Some(k) = ty.find('[') {
        matches!(v, Value::Sequence(_))
            && (ty[k..] == *"[]"
                || matches!(v, Value::Sequence(s) if format!("[{}]", s.len()) == ty[k..]))
    } else {
        match ty {
            "bool" => v.is_bool(),
            "string" | "wstring" => v.is_string(),
            "float32" | "float64" => v.is_f64(),
            t if PRIMITIVES.contains(&t) => v.is_u64() || v.is_i64(),
            t => match nested(t) {
                Some(fields) => {
                    check_value(t, fields, v);
                    true
                }
                None => panic!("{type_name}.{name}: no Rust type registered for {t}"),
            },
        }
    };
    assert!(ok, "{type_name}.{name}: declared {ty}, serialized as {v:?}");
}

/// The descriptor of a nested message type by its `.msg` spelling.
fn nested(ty: &str) -> Option<&'static [(&'static str, &'static str)]> {
    Some(match ty {
        "builtin_interfaces/Time" => bi::Time::FIELDS,
        "builtin_interfaces/Duration" => bi::Duration::FIELDS,
        "std_msgs/Header" => std_msgs::Header::FIELDS,
        "std_msgs/ColorRGBA" => std_msgs::ColorRGBA::FIELDS,
        "geometry_msgs/Point" => gm::Point::FIELDS,
        "geometry_msgs/Vector3" => gm::Vector3::FIELDS,
        "geometry_msgs/Quaternion" => gm::Quaternion::FIELDS,
        "geometry_msgs/Pose" => gm::Pose::FIELDS,
        "geometry_msgs/PoseStamped" => gm::PoseStamped::FIELDS,
        "geometry_msgs/Transform" => gm::Transform::FIELDS,
        "geometry_msgs/TransformStamped" => gm::TransformStamped::FIELDS,
        "geometry_msgs/Twist" => gm::Twist::FIELDS,
        "trajectory_msgs/JointTrajectoryPoint" => tm::JointTrajectoryPoint::FIELDS,
        "trajectory_msgs/JointTrajectory" => tm::JointTrajectory::FIELDS,
        "trajectory_msgs/MultiDOFJointTrajectoryPoint" => tm::MultiDOFJointTrajectoryPoint::FIELDS,
        "trajectory_msgs/MultiDOFJointTrajectory" => tm::MultiDOFJointTrajectory::FIELDS,
        "control_msgs/JointTolerance" => cm::JointTolerance::FIELDS,
        "control_msgs/JointComponentTolerance" => cm::JointComponentTolerance::FIELDS,
        "sensor_msgs/PointField" => sm::PointField::FIELDS,
        "sensor_msgs/PointCloud2" => sm::PointCloud2::FIELDS,
        "sensor_msgs/CompressedImage" => sm::CompressedImage::FIELDS,
        "visualization_msgs/UVCoordinate" => viz::UVCoordinate::FIELDS,
        "visualization_msgs/MeshFile" => viz::MeshFile::FIELDS,
        "visualization_msgs/Marker" => viz::Marker::FIELDS,
        "vantage_msgs/Grasp" => vm::Grasp::FIELDS,
        _ => return None,
    })
}

fn msg_defs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../msg_defs/vantage_msgs")
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn check_msg<T: RosType>(file: &str) {
    let path = msg_defs().join("msg").join(file);
    let parsed = parse_msg(&read(&path), "vantage_msgs")
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        descriptor::<T>(),
        parsed,
        "{} vs {}",
        T::TYPE_NAME,
        path.display()
    );
    check_serde_layout::<T>();
}

fn check_srv<S: RosService>(file: &str) {
    let path = msg_defs().join("srv").join(file);
    let text = read(&path);
    let mut parts = text.split("\n---");
    let (Some(req), Some(resp), None) = (parts.next(), parts.next(), parts.next()) else {
        panic!("{}: expected one `---` separator", path.display())
    };
    let parse =
        |s| parse_msg(s, "vantage_msgs").unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        descriptor::<S::Request>(),
        parse(req),
        "{} request",
        S::TYPE_NAME
    );
    assert_eq!(
        descriptor::<S::Response>(),
        parse(resp),
        "{} response",
        S::TYPE_NAME
    );
    assert_eq!(S::Request::TYPE_NAME, format!("{}_Request", S::TYPE_NAME));
    assert_eq!(S::Response::TYPE_NAME, format!("{}_Response", S::TYPE_NAME));
    check_serde_layout::<S::Request>();
    check_serde_layout::<S::Response>();
}

#[test]
fn every_vantage_interface_file_has_a_checked_rust_type() {
    let mut seen = Vec::new();
    for dir in ["msg", "srv"] {
        for entry in std::fs::read_dir(msg_defs().join(dir)).expect("msg_defs readable") {
            let path = entry.expect("dir entry").path();
            let name = path
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or_default()
                .to_string();
            match name.as_str() {
                "Grasp.msg" => check_msg::<vm::Grasp>(&name),
                "GraspResult.msg" => check_msg::<vm::GraspResult>(&name),
                "ViewsphereStep.msg" => check_msg::<vm::ViewsphereStep>(&name),
                "StepStatus.msg" => check_msg::<vm::StepStatus>(&name),
                "SynthesizeGrasp.srv" => check_srv::<vm::SynthesizeGrasp>(&name),
                "ResetScene.srv" => check_srv::<vm::ResetScene>(&name),
                "StartEpisode.srv" => check_srv::<vm::StartEpisode>(&name),
                other => panic!("{other}: interface file without a Rust type in vantage-msgs"),
            }
            seen.push(name);
        }
    }
    assert_eq!(seen.len(), 7, "checked {seen:?}");
}

#[test]
fn viewsphere_step_constants_match_the_msg_file() {
    let text = read(&msg_defs().join("msg/ViewsphereStep.msg"));
    let consts: Vec<(String, u8)> = text
        .lines()
        .filter_map(|l| l.strip_prefix("uint8 "))
        .filter_map(|l| l.split_once('='))
        .map(|(n, v)| {
            (
                n.trim().to_string(),
                v.trim().parse().expect("constant value"),
            )
        })
        .collect();
    let rust = [
        ("N", vm::ViewsphereStep::N),
        ("NW", vm::ViewsphereStep::NW),
        ("W", vm::ViewsphereStep::W),
        ("SW", vm::ViewsphereStep::SW),
        ("S", vm::ViewsphereStep::S),
        ("SE", vm::ViewsphereStep::SE),
        ("E", vm::ViewsphereStep::E),
        ("NE", vm::ViewsphereStep::NE),
    ];
    let rust: Vec<(String, u8)> = rust.iter().map(|(n, v)| ((*n).to_string(), *v)).collect();
    assert_eq!(consts, rust);
}

/// Upstream Jazzy definitions (fields only) of the standard types used here.
const UPSTREAM: &[(&str, &str)] = &[
    ("builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec"),
    (
        "builtin_interfaces/msg/Duration",
        "int32 sec\nuint32 nanosec",
    ),
    (
        "std_msgs/msg/Header",
        "builtin_interfaces/Time stamp\nstring frame_id",
    ),
    ("std_msgs/msg/String", "string data"),
    (
        "std_msgs/msg/ColorRGBA",
        "float32 r\nfloat32 g\nfloat32 b\nfloat32 a",
    ),
    ("geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z"),
    (
        "geometry_msgs/msg/Vector3",
        "float64 x\nfloat64 y\nfloat64 z",
    ),
    (
        "geometry_msgs/msg/Quaternion",
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
    ),
    (
        "geometry_msgs/msg/Pose",
        "Point position\nQuaternion orientation",
    ),
    (
        "geometry_msgs/msg/PoseStamped",
        "std_msgs/Header header\nPose pose",
    ),
    (
        "geometry_msgs/msg/Transform",
        "Vector3 translation\nQuaternion rotation",
    ),
    (
        "geometry_msgs/msg/TransformStamped",
        "std_msgs/Header header\nstring child_frame_id\nTransform transform",
    ),
    (
        "geometry_msgs/msg/Twist",
        "Vector3  linear\nVector3  angular",
    ),
    (
        "trajectory_msgs/msg/JointTrajectoryPoint",
        "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\n\
         builtin_interfaces/Duration time_from_start",
    ),
    (
        "trajectory_msgs/msg/JointTrajectory",
        "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points",
    ),
    (
        "trajectory_msgs/msg/MultiDOFJointTrajectoryPoint",
        "geometry_msgs/Transform[] transforms\ngeometry_msgs/Twist[] velocities\n\
         geometry_msgs/Twist[] accelerations\nbuiltin_interfaces/Duration time_from_start",
    ),
    (
        "trajectory_msgs/msg/MultiDOFJointTrajectory",
        "std_msgs/Header header\nstring[] joint_names\nMultiDOFJointTrajectoryPoint[] points",
    ),
    (
        "sensor_msgs/msg/PointField",
        "uint8 INT8    = 1\nuint8 FLOAT64 = 8\nstring name\nuint32 offset\nuint8  datatype\nuint32 count",
    ),
    (
        "sensor_msgs/msg/PointCloud2",
        "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool    is_bigendian\n\
         uint32  point_step\nuint32  row_step\nuint8[] data\nbool is_dense",
    ),
    (
        "sensor_msgs/msg/JointState",
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
    ),
    (
        "sensor_msgs/msg/CompressedImage",
        "std_msgs/Header header\nstring format\nuint8[] data",
    ),
    (
        "tf2_msgs/msg/TFMessage",
        "geometry_msgs/TransformStamped[] transforms",
    ),
    (
        "visualization_msgs/msg/UVCoordinate",
        "float32 u\nfloat32 v",
    ),
    (
        "visualization_msgs/msg/MeshFile",
        "string filename\nuint8[] data",
    ),
    (
        "visualization_msgs/msg/Marker",
        "int32 ARROW=0\nint32 TRIANGLE_LIST=11\nint32 ADD=0\nint32 DELETEALL=3\n\
         std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\ngeometry_msgs/Pose pose\n\
         geometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\nbuiltin_interfaces/Duration lifetime\n\
         bool frame_locked\ngeometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\nstring texture_resource\n\
         sensor_msgs/CompressedImage texture\nUVCoordinate[] uv_coordinates\nstring text\nstring mesh_resource\n\
         MeshFile mesh_file\nbool mesh_use_embedded_materials",
    ),
    ("visualization_msgs/msg/MarkerArray", "Marker[] markers"),
    ("std_srvs/srv/Trigger_Request", ""),
    (
        "std_srvs/srv/Trigger_Response",
        "bool success\nstring message",
    ),
];

fn check_upstream<T: RosType>() {
    let Some((_, def)) = UPSTREAM.iter().find(|(n, _)| *n == T::TYPE_NAME) else {
        panic!("{}: no upstream definition in the test", T::TYPE_NAME)
    };
    let package = T::package();
    let parsed = parse_msg(def, package).expect("upstream definition parses");
    assert_eq!(descriptor::<T>(), parsed, "{}", T::TYPE_NAME);
    check_serde_layout::<T>();
}

#[test]
fn standard_types_match_upstream_jazzy() {
    check_upstream::<bi::Time>();
    check_upstream::<bi::Duration>();
    check_upstream::<std_msgs::Header>();
    check_upstream::<std_msgs::StringMsg>();
    check_upstream::<std_msgs::ColorRGBA>();
    check_upstream::<gm::Point>();
    check_upstream::<gm::Vector3>();
    check_upstream::<gm::Quaternion>();
    check_upstream::<gm::Pose>();
    check_upstream::<gm::PoseStamped>();
    check_upstream::<gm::Transform>();
    check_upstream::<gm::TransformStamped>();
    check_upstream::<gm::Twist>();
    check_upstream::<tm::JointTrajectoryPoint>();
    check_upstream::<tm::JointTrajectory>();
    check_upstream::<tm::MultiDOFJointTrajectoryPoint>();
    check_upstream::<tm::MultiDOFJointTrajectory>();
    check_upstream::<sm::PointField>();
    check_upstream::<sm::PointCloud2>();
    check_upstream::<sm::JointState>();
    check_upstream::<sm::CompressedImage>();
    check_upstream::<tf2_msgs::TFMessage>();
    check_upstream::<viz::UVCoordinate>();
    check_upstream::<viz::MeshFile>();
    check_upstream::<viz::Marker>();
    check_upstream::<viz::MarkerArray>();
    check_upstream::<std_srvs::TriggerRequest>();
    check_upstream::<std_srvs::TriggerResponse>();
    assert_eq!(std_srvs::Trigger::TYPE_NAME, "std_srvs/srv/Trigger");
}

fn control_msgs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/python/interfaces/control_msgs")
}

fn check_against<T: RosType>(text: &str, what: &str) {
    let parsed = parse_msg(text, T::package()).unwrap_or_else(|e| panic!("{what}: {e}"));
    assert_eq!(descriptor::<T>(), parsed, "{} vs {what}", T::TYPE_NAME);
    check_serde_layout::<T>();
}

/// The Jazzy control_msgs files copied into the repository (the rclpy peer builds its
/// types from the same files).
#[test]
fn control_msgs_match_the_copied_jazzy_definitions() {
    let dir = control_msgs_dir();
    for (file, check) in [
        (
            "msg/JointTolerance.msg",
            check_against::<cm::JointTolerance> as fn(&str, &str),
        ),
        (
            "msg/JointComponentTolerance.msg",
            check_against::<cm::JointComponentTolerance>,
        ),
    ] {
        check(&read(&dir.join(file)), file);
    }
    let text = read(&dir.join("action/FollowJointTrajectory.action"));
    let mut parts = text.split("\n---");
    let (Some(goal), Some(result), Some(feedback), None) =
        (parts.next(), parts.next(), parts.next(), parts.next())
    else {
        panic!("FollowJointTrajectory.action: expected two `---` separators")
    };
    type A = cm::FollowJointTrajectory;
    check_against::<<A as RosAction>::Goal>(goal, "goal");
    check_against::<<A as RosAction>::Result>(result, "result");
    check_against::<<A as RosAction>::Feedback>(feedback, "feedback");
    assert_eq!(A::TYPE_NAME, "control_msgs/action/FollowJointTrajectory");
    for (part, name) in [
        (<A as RosAction>::Goal::TYPE_NAME, "Goal"),
        (<A as RosAction>::Result::TYPE_NAME, "Result"),
        (<A as RosAction>::Feedback::TYPE_NAME, "Feedback"),
    ] {
        assert_eq!(part, format!("{}_{name}", A::TYPE_NAME));
    }
    // The result's error codes are the file's constants.
    let consts: Vec<(String, i32)> = result
        .lines()
        .filter_map(|l| l.strip_prefix("int32 "))
        .filter_map(|l| l.split_once('='))
        .map(|(n, v)| (n.trim().to_string(), v.trim().parse().expect("constant")))
        .collect();
    assert_eq!(consts.len(), 6, "{consts:?}");
    for (name, value) in consts {
        assert_eq!(cm::FollowJointTrajectoryResult::code_name(value), name);
    }
}

#[test]
fn parser_handles_comments_constants_defaults_and_arrays() {
    let text = "# c\nuint8 A=1 # k\nint32 B = 2\nfloat64 x 0.5 # default\nPoint[4] corners\nstring[] names  # trailing\n";
    let parsed = parse_msg(text, "pkg").unwrap();
    let want: Vec<Field> = vec![
        ("x".into(), "float64".into()),
        ("corners".into(), "pkg/Point[4]".into()),
        ("names".into(), "string[]".into()),
    ];
    assert_eq!(parsed, want);
    assert!(parse_msg("lonely", "pkg").is_err());
}
