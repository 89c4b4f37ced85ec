//! The standard ROS 2 command line: `--ros-args ... [--]`.

use std::path::PathBuf;

/// A command line that is not valid ROS 2 arguments.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ArgsError {
    /// An argument after `--ros-args` that ROS 2 does not define (or this crate does not
    /// support).
    #[error(
        "unknown ROS argument {arg:?} (supported: --params-file, -p/--param, -r/--remap, --log-level, --enclave)"
    )]
    Unknown {
        /// The argument.
        arg: String,
    },
    /// A flag given as the last argument, without its value.
    #[error("{flag} needs a value")]
    MissingValue {
        /// The flag.
        flag: String,
    },
    /// A `-p`/`-r` value that is not `name:=value`.
    #[error("{flag} {value:?}: expected [node:]name:=value")]
    BadAssignment {
        /// The flag.
        flag: String,
        /// What followed it.
        value: String,
    },
    /// A `--log-level` that is not debug/info/warn/error/fatal.
    #[error("--log-level {given:?}: expected debug, info, warn, error or fatal")]
    BadLogLevel {
        /// What was given.
        given: String,
    },
}

/// Log severity, as `--log-level` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LogLevel {
    /// Debug.
    Debug,
    /// Info (the default).
    Info,
    /// Warn.
    Warn,
    /// Error.
    Error,
    /// Fatal.
    Fatal,
}

impl LogLevel {
    fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "debug" => LogLevel::Debug,
            "info" => LogLevel::Info,
            "warn" | "warning" => LogLevel::Warn,
            "error" => LogLevel::Error,
            "fatal" => LogLevel::Fatal,
            _ => return None,
        })
    }

    /// The upper-case name (`"WARN"`).
    pub fn name(self) -> &'static str {
        match self {
            LogLevel::Debug => "DEBUG",
            LogLevel::Info => "INFO",
            LogLevel::Warn => "WARN",
            LogLevel::Error => "ERROR",
            LogLevel::Fatal => "FATAL",
        }
    }
}

/// A `[node:]from:=to` rule of `-r`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Applies only to this node name, or to every node.
    pub node: Option<String>,
    /// Name to replace (relative names are resolved in the node's namespace).
    pub from: String,
    /// Replacement.
    pub to: String,
}

/// A `[node:]name:=value` of `-p`: `value` is YAML, as in ROS.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamOverride {
    /// Applies only to this node name, or to every node.
    pub node: Option<String>,
    /// Dotted parameter name (`grasp.opening`).
    pub name: String,
    /// The value as written (parsed as YAML when applied).
    pub value: String,
}

/// The parsed ROS 2 arguments of a process.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RosArgs {
    /// `--params-file` files, in order (later ones override earlier ones).
    pub params_files: Vec<PathBuf>,
    /// `-p` overrides, in order (applied after every file).
    pub params: Vec<ParamOverride>,
    /// `-r` topic/service remaps (without `__ns` / `__node`).
    pub remaps: Vec<Remap>,
    /// `-r __ns:=/foo`, with its optional node prefix.
    pub namespace: Vec<(Option<String>, String)>,
    /// `-r __node:=name`, with its optional node prefix.
    pub node_name: Vec<(Option<String>, String)>,
    /// `--log-level` (only the global form `--log-level LEVEL` and `name:=LEVEL` for this
    /// node's logger are supported).
    pub log_level: Option<LogLevel>,
    /// Arguments accepted but ignored (`--enclave`), as warnings to print.
    pub warnings: Vec<String>,
}

/// Splits `[node:]name:=value`.
fn split_assignment(flag: &str, s: &str) -> Result<(Option<String>, String, String), ArgsError> {
    let bad = || ArgsError::BadAssignment {
        flag: flag.to_string(),
        value: s.to_string(),
    };
    let (lhs, value) = s.split_once(":=").ok_or_else(bad)?;
    let (node, name) = match lhs.split_once(':') {
        Some((node, name)) => (Some(node.to_string()), name),
        None => (None, lhs),
    };
    if name.is_empty() || node.as_deref() == Some("") {
        return Err(bad());
    }
    Ok((node, name.to_string(), value.to_string()))
}

impl RosArgs {
    /// Parses a command line (without the program name): returns the arguments that are
    /// not ROS arguments (those before `--ros-args` and after a closing `--`) and the ROS
    /// arguments. Several `--ros-args` sections are allowed, as in ROS.
    ///
    /// ```
    /// use vantage_ros::RosArgs;
    /// let argv = ["--verbose", "--ros-args", "-p", "rate:=5.0", "-r", "__ns:=/sim", "--", "x"];
    /// let (rest, ros) = RosArgs::parse(argv.iter().map(|s| s.to_string())).unwrap();
    /// assert_eq!(rest, ["--verbose", "x"]);
    /// assert_eq!(ros.params[0].name, "rate");
    /// assert_eq!(ros.namespace[0].1, "/sim");
    /// ```
    pub fn parse(
        args: impl IntoIterator<Item = String>,
    ) -> Result<(Vec<String>, RosArgs), ArgsError> {
        let mut rest = Vec::new();
        let mut ros = RosArgs::default();
        let mut it = args.into_iter();
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if !in_ros {
                if arg == "--ros-args" {
                    in_ros = true;
                } else {
                    rest.push(arg);
                }
                continue;
            }
            let mut value = |flag: &str| {
                it.next().ok_or_else(|| ArgsError::MissingValue {
                    flag: flag.to_string(),
                })
            };
            match arg.as_str() {
                "--" => in_ros = false,
                "--ros-args" => {}
                "--params-file" => ros.params_files.push(PathBuf::from(value(&arg)?)),
                "-p" | "--param" => {
                    let v = value(&arg)?;
                    let (node, name, value) = split_assignment(&arg, &v)?;
                    ros.params.push(ParamOverride { node, name, value });
                }
                "-r" | "--remap" => {
                    let v = value(&arg)?;
                    let (node, from, to) = split_assignment(&arg, &v)?;
                    match from.as_str() {
                        "__ns" => ros.namespace.push((node, to)),
                        "__node" | "__name" => ros.node_name.push((node, to)),
                        _ => ros.remaps.push(Remap { node, from, to }),
                    }
                }
                "--log-level" => {
                    let v = value(&arg)?;
                    let level = v.rsplit_once(":=").map_or(v.as_str(), |(_, l)| l);
                    ros.log_level = Some(
                        LogLevel::parse(level)
                            .ok_or(ArgsError::BadLogLevel { given: v.clone() })?,
                    );
                }
                "-e" | "--enclave" => {
                    let v = value(&arg)?;
                    ros.warnings.push(format!(
                        "{arg} {v} ignored: DDS security is not enabled in this build"
                    ));
                }
                _ => return Err(ArgsError::Unknown { arg }),
            }
        }
        Ok((rest, ros))
    }

    /// [`RosArgs::parse`] of this process's arguments (without the program name).
    pub fn from_env() -> Result<(Vec<String>, RosArgs), ArgsError> {
        Self::parse(std::env::args().skip(1))
    }

    /// The node name to use: the last `__node` remap for `default_name` or for every node,
    /// else `default_name`.
    pub fn resolved_node_name(&self, default_name: &str) -> String {
        self.node_name
            .iter()
            .rev()
            .find(|(n, _)| n.as_deref().is_none_or(|n| n == default_name))
            .map_or_else(|| default_name.to_string(), |(_, v)| v.clone())
    }

    /// The namespace to use (absolute, `/` when not given) for the node `node_name`
    /// (the name before `__node` remapping, as rcl matches it).
    pub fn resolved_namespace(&self, node_name: &str) -> String {
        let ns = self
            .namespace
            .iter()
            .rev()
            .find(|(n, _)| n.as_deref().is_none_or(|n| n == node_name))
            .map_or("/", |(_, v)| v.as_str());
        let ns = ns.trim_end_matches('/');
        if ns.is_empty() {
            "/".to_string()
        } else if ns.starts_with('/') {
            ns.to_string()
        } else {
            format!("/{ns}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(a: &[&str]) -> Result<(Vec<String>, RosArgs), ArgsError> {
        RosArgs::parse(a.iter().map(|s| s.to_string()))
    }

    #[test]
    fn full_command_line() {
        let (rest, ros) = parse(&[
            "prog_arg",
            "--ros-args",
            "--params-file",
            "/tmp/p.yaml",
            "-p",
            "grasp.opening:=0.06",
            "--param",
            "camera_sim:seed:=3",
            "-r",
            "/camera/depth/points:=/cam/points",
            "--remap",
            "stitcher:reset:=reset2",
            "-r",
            "__ns:=/robot",
            "-r",
            "camera_sim:__node:=cam",
            "--log-level",
            "WARN",
            "--enclave",
            "/e",
            "--",
            "after",
        ])
        .unwrap();
        assert_eq!(rest, ["prog_arg", "after"]);
        assert_eq!(ros.params_files, [PathBuf::from("/tmp/p.yaml")]);
        assert_eq!(
            ros.params[0],
            ParamOverride {
                node: None,
                name: "grasp.opening".into(),
                value: "0.06".into()
            }
        );
        assert_eq!(ros.params[1].node.as_deref(), Some("camera_sim"));
        assert_eq!(ros.remaps.len(), 2);
        assert_eq!(
            ros.remaps[1],
            Remap {
                node: Some("stitcher".into()),
                from: "reset".into(),
                to: "reset2".into()
            }
        );
        assert_eq!(ros.resolved_namespace("camera_sim"), "/robot");
        assert_eq!(ros.resolved_node_name("camera_sim"), "cam");
        assert_eq!(ros.resolved_node_name("stitcher"), "stitcher");
        assert_eq!(ros.log_level, Some(LogLevel::Warn));
        assert_eq!(ros.warnings.len(), 1);
    }

    #[test]
    fn no_ros_args_leaves_everything() {
        let (rest, ros) = parse(&["a", "-p", "x:=1"]).unwrap();
        assert_eq!(rest, ["a", "-p", "x:=1"]);
        assert_eq!(ros, RosArgs::default());
        assert_eq!(ros.resolved_namespace("n"), "/");
    }

    #[test]
    fn errors() {
        assert_eq!(
            parse(&["--ros-args", "--frobnicate"]).unwrap_err(),
            ArgsError::Unknown {
                arg: "--frobnicate".into()
            }
        );
        assert_eq!(
            parse(&["--ros-args", "-p"]).unwrap_err(),
            ArgsError::MissingValue { flag: "-p".into() }
        );
        assert!(matches!(
            parse(&["--ros-args", "-p", "x=1"]),
            Err(ArgsError::BadAssignment { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "-r", ":=y"]),
            Err(ArgsError::BadAssignment { .. })
        ));
        assert!(matches!(
            parse(&["--ros-args", "--log-level", "loud"]),
            Err(ArgsError::BadLogLevel { .. })
        ));
    }

    #[test]
    fn relative_namespace_is_made_absolute() {
        let (_, ros) = parse(&["--ros-args", "-r", "__ns:=robot/"]).unwrap();
        assert_eq!(ros.resolved_namespace("x"), "/robot");
    }
}
