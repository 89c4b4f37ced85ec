//! ROS name resolution (`~/x`, relative, absolute) and `-r` remapping.

use crate::args::Remap;

/// A topic or service name that cannot be resolved.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid ROS name {name:?}: {reason}")]
pub struct NameError {
    /// The name given (after remapping, if any).
    pub name: String,
    /// What is wrong.
    pub reason: &'static str,
}

/// Resolves `name` for node `node` in namespace `ns` (absolute, no trailing `/`):
/// `~/x` -> `<ns>/<node>/x`, `x` -> `<ns>/x`, `/x` stays.
pub fn resolve(name: &str, ns: &str, node: &str) -> Result<String, NameError> {
    let err = |reason| NameError {
        name: name.to_string(),
        reason,
    };
    let ns = ns.trim_end_matches('/');
    let full = if name == "~" {
        format!("{ns}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else if name.starts_with('~') {
        return Err(err("`~` must be followed by `/`"));
    } else if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{ns}/{name}")
    };
    if full.len() < 2 || full.ends_with('/') {
        return Err(err("empty or ends with `/`"));
    }
    if full.contains("//") || full.contains("__") {
        return Err(err("repeated `/` or `_`"));
    }
    for token in full[1..].split('/') {
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err(err("a token starts with a digit"));
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(err("only [A-Za-z0-9_/] are allowed"));
        }
    }
    Ok(full)
}

/// Resolves `name`, then applies the first matching remap rule (rules match on resolved
/// names; node-targeted rules only for `node`).
pub fn resolve_remapped(
    name: &str,
    ns: &str,
    node: &str,
    remaps: &[Remap],
) -> Result<String, NameError> {
    let resolved = resolve(name, ns, node)?;
    for r in remaps {
        if r.node.as_deref().is_some_and(|n| n != node) {
            continue;
        }
        if resolve(&r.from, ns, node)? == resolved {
            return resolve(&r.to, ns, node);
        }
    }
    Ok(resolved)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution() {
        assert_eq!(
            resolve("~/reset", "/", "stitcher").unwrap(),
            "/stitcher/reset"
        );
        assert_eq!(resolve("points", "/robot", "cam").unwrap(), "/robot/points");
        assert_eq!(resolve("/tf", "/robot", "cam").unwrap(), "/tf");
        assert_eq!(
            resolve("camera/depth/points", "/", "cam").unwrap(),
            "/camera/depth/points"
        );
        for bad in ["", "/", "a//b", "~x", "a/", "9a", "a b", "a__b"] {
            assert!(resolve(bad, "/", "n").is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn remapping() {
        let rules = vec![
            Remap {
                node: Some("other".into()),
                from: "/tf".into(),
                to: "/nope".into(),
            },
            Remap {
                node: None,
                from: "points".into(),
                to: "/cam/points".into(),
            },
            Remap {
                node: Some("cam".into()),
                from: "~/reset".into(),
                to: "reset_all".into(),
            },
        ];
        assert_eq!(resolve_remapped("/tf", "/", "cam", &rules).unwrap(), "/tf");
        assert_eq!(
            resolve_remapped("points", "/", "cam", &rules).unwrap(),
            "/cam/points"
        );
        assert_eq!(
            resolve_remapped("/points", "/", "cam", &rules).unwrap(),
            "/cam/points"
        );
        assert_eq!(
            resolve_remapped("~/reset", "/r", "cam", &rules).unwrap(),
            "/r/reset_all"
        );
        assert_eq!(
            resolve_remapped("~/reset", "/r", "x", &rules).unwrap(),
            "/r/x/reset"
        );
    }
}
