//! DDS context from the ROS 2 environment (`ROS_DOMAIN_ID`,
//! `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`).
//!
//! ros2-client's `Context::new()` always uses domain 0 and reads no environment; this
//! module reads the variables and builds the RustDDS participant itself.

use std::net::Ipv4Addr;

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, ContextOptions};

use crate::RosError;

/// Where discovery may reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// The default: every interface (multicast and unicast).
    Subnet,
    /// Only this host: RustDDS advertises only 127.0.0.1 and joins no multicast group
    /// (the loopback interface has none); peers on this host are found by unicast SPDP to
    /// the well-known localhost ports. Not a hard ACL: sockets still bind to all
    /// interfaces.
    Localhost,
}

/// DDS settings of a context.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DdsSettings {
    /// `ROS_DOMAIN_ID` (0 when unset).
    pub domain_id: u16,
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` / `ROS_LOCALHOST_ONLY`.
    pub range: DiscoveryRange,
}

/// The largest domain id whose RTPS ports fit (ROS documents 0..=232 on Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

impl DdsSettings {
    /// Reads the settings from the environment, with warnings for values accepted but
    /// not fully honoured.
    pub fn from_env() -> Result<(Self, Vec<String>), RosError> {
        Self::from_vars(|k| std::env::var(k).ok())
    }

    /// [`DdsSettings::from_env`] over a variable lookup (for tests).
    pub fn from_vars(
        get: impl Fn(&str) -> Option<String>,
    ) -> Result<(Self, Vec<String>), RosError> {
        let mut warnings = Vec::new();
        let env_err = |var: &'static str, value: &str, reason: &'static str| RosError::Env {
            var,
            value: value.to_string(),
            reason,
        };
        let domain_id = match get("ROS_DOMAIN_ID").map(|s| s.trim().to_string()) {
            None => 0,
            Some(s) if s.is_empty() => 0,
            Some(s) => match s.parse::<u16>() {
                Ok(id) if id <= MAX_DOMAIN_ID => id,
                _ => {
                    return Err(env_err(
                        "ROS_DOMAIN_ID",
                        &s,
                        "expected an integer in 0..=232",
                    ));
                }
            },
        };
        let localhost_only = get("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1");
        let range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE")
            .map(|s| s.trim().to_ascii_uppercase())
            .as_deref()
        {
            None | Some("") | Some("SYSTEM_DEFAULT") if localhost_only => DiscoveryRange::Localhost,
            None | Some("") | Some("SYSTEM_DEFAULT") | Some("SUBNET") => DiscoveryRange::Subnet,
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some("OFF") => {
                warnings.push("ROS_AUTOMATIC_DISCOVERY_RANGE=OFF is not supported by RustDDS; using LOCALHOST".to_string());
                DiscoveryRange::Localhost
            }
            Some(other) => {
                return Err(env_err(
                    "ROS_AUTOMATIC_DISCOVERY_RANGE",
                    other,
                    "expected SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT",
                ));
            }
        };
        if get("ROS_STATIC_PEERS").is_some_and(|v| !v.trim().is_empty()) {
            warnings
                .push("ROS_STATIC_PEERS is not supported by RustDDS and is ignored".to_string());
        }
        Ok((DdsSettings { domain_id, range }, warnings))
    }

    /// Builds a ros2-client context with these settings.
    pub fn context(&self) -> Result<Context, RosError> {
        let dds = |e: &dyn std::fmt::Display| RosError::Dds {
            what: "create DDS participant",
            message: e.to_string(),
        };
        match self.range {
            DiscoveryRange::Subnet => {
                Context::with_options(ContextOptions::new().domain_id(self.domain_id))
                    .map_err(|e| dds(&e))
            }
            DiscoveryRange::Localhost => {
                let participant = DomainParticipantBuilder::new(self.domain_id)
                    .with_only_networks([Ipv4Addr::LOCALHOST])
                    .same_host_loopback(true)
                    .build()
                    .map_err(|e| dds(&e))?;
                Context::from_domain_participant(participant).map_err(|e| dds(&e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars(pairs: &'static [(&'static str, &'static str)]) -> impl Fn(&str) -> Option<String> {
        move |k| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| (*v).to_string())
        }
    }

    #[test]
    fn environment_is_read() {
        let (s, w) = DdsSettings::from_vars(vars(&[])).unwrap();
        assert_eq!(
            s,
            DdsSettings {
                domain_id: 0,
                range: DiscoveryRange::Subnet
            }
        );
        assert!(w.is_empty());
        let (s, _) = DdsSettings::from_vars(vars(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost"),
        ]))
        .unwrap();
        assert_eq!(
            s,
            DdsSettings {
                domain_id: 42,
                range: DiscoveryRange::Localhost
            }
        );
        let (s, _) = DdsSettings::from_vars(vars(&[("ROS_LOCALHOST_ONLY", "1")])).unwrap();
        assert_eq!(s.range, DiscoveryRange::Localhost);
        let (_, w) = DdsSettings::from_vars(vars(&[
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF"),
            ("ROS_STATIC_PEERS", "10.0.0.2"),
        ]))
        .unwrap();
        assert_eq!(w.len(), 2);
        assert!(DdsSettings::from_vars(vars(&[("ROS_DOMAIN_ID", "233")])).is_err());
        assert!(DdsSettings::from_vars(vars(&[("ROS_DOMAIN_ID", "x")])).is_err());
        assert!(
            DdsSettings::from_vars(vars(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "MARS")])).is_err()
        );
    }
}
