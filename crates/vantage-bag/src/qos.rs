//! QoS profiles as rosbag2 records them (`offered_qos_profiles`, metadata version 9).
//!
//! rosbag2 serializes the QoS of every publisher it saw on a topic as a YAML list, with
//! the policies as rmw's strings (`keep_last`, `reliable`, `transient_local`, ...), and
//! stores that YAML *as a string* in the channel's `offered_qos_profiles` metadata and in
//! `metadata.yaml`.

use serde::{Deserialize, Serialize};

/// History policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum History {
    /// Keep the last `depth` samples.
    KeepLast,
    /// Keep everything.
    KeepAll,
    /// The middleware's default.
    SystemDefault,
    /// Not known (how rmw reports the history of a remote publisher).
    Unknown,
}

/// Reliability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    /// Retransmit until acknowledged.
    Reliable,
    /// Fire and forget.
    BestEffort,
    /// The middleware's default.
    SystemDefault,
    /// Not known.
    Unknown,
}

/// Durability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Durability {
    /// Late joiners get nothing old.
    Volatile,
    /// Late joiners get the publisher's history ("latched").
    TransientLocal,
    /// The middleware's default.
    SystemDefault,
    /// Not known.
    Unknown,
}

/// Liveliness policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Liveliness {
    /// Asserted by the middleware.
    Automatic,
    /// Asserted by the publisher.
    ManualByTopic,
    /// The middleware's default.
    SystemDefault,
    /// Not known.
    Unknown,
}

/// A duration as rmw writes it; [`RosDuration::INFINITE`] is rmw's "infinite".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RosDuration {
    /// Seconds.
    pub sec: u64,
    /// Nanoseconds.
    pub nsec: u64,
}

impl RosDuration {
    /// `RMW_DURATION_INFINITE` (`i64::MAX` nanoseconds).
    pub const INFINITE: RosDuration = RosDuration {
        sec: 9_223_372_036,
        nsec: 854_775_807,
    };

    /// From nanoseconds; `None` (no limit) is [`RosDuration::INFINITE`].
    pub fn from_nanos(nanos: Option<u64>) -> Self {
        match nanos {
            Some(n) if n < i64::MAX as u64 => RosDuration {
                sec: n / 1_000_000_000,
                nsec: n % 1_000_000_000,
            },
            _ => Self::INFINITE,
        }
    }
}

/// One QoS profile, in rosbag2's field order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct QosProfile {
    /// History.
    pub history: History,
    /// History depth (0 when unknown).
    pub depth: u32,
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// Deadline.
    pub deadline: RosDuration,
    /// Lifespan.
    pub lifespan: RosDuration,
    /// Liveliness.
    pub liveliness: Liveliness,
    /// Liveliness lease duration.
    pub liveliness_lease_duration: RosDuration,
    /// Always false for ROS topics.
    pub avoid_ros_namespace_conventions: bool,
}

impl QosProfile {
    /// A profile with the given core policies and rmw's defaults for the rest.
    pub fn new(
        history: History,
        depth: u32,
        reliability: Reliability,
        durability: Durability,
    ) -> Self {
        QosProfile {
            history,
            depth,
            reliability,
            durability,
            deadline: RosDuration::INFINITE,
            lifespan: RosDuration::INFINITE,
            liveliness: Liveliness::Automatic,
            liveliness_lease_duration: RosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }
}

/// The YAML string rosbag2 stores as `offered_qos_profiles` (an empty string for no
/// profiles, as rosbag2 writes for a topic without publishers).
///
/// ```
/// use vantage_bag::qos::*;
/// let p = QosProfile::new(History::KeepLast, 1, Reliability::Reliable, Durability::TransientLocal);
/// let yaml = offered_qos_yaml(&[p]);
/// assert!(yaml.starts_with("- history: keep_last\n  depth: 1\n  reliability: reliable\n"));
/// assert_eq!(parse_offered_qos(&yaml).unwrap(), vec![p]);
/// ```
pub fn offered_qos_yaml(profiles: &[QosProfile]) -> String {
    if profiles.is_empty() {
        return String::new();
    }
    // A Vec of plain structs and unit enums always serializes.
    serde_yaml::to_string(profiles).unwrap_or_default()
}

/// Parses an `offered_qos_profiles` string (the inverse of [`offered_qos_yaml`]).
pub fn parse_offered_qos(yaml: &str) -> Result<Vec<QosProfile>, serde_yaml::Error> {
    if yaml.trim().is_empty() {
        return Ok(Vec::new());
    }
    serde_yaml::from_str(yaml)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_matches_rosbag2_layout() {
        let p = QosProfile::new(
            History::Unknown,
            0,
            Reliability::BestEffort,
            Durability::Volatile,
        );
        let yaml = offered_qos_yaml(&[p, p]);
        let want_one = "- history: unknown\n  depth: 0\n  reliability: best_effort\n  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false\n";
        assert_eq!(yaml, format!("{want_one}{want_one}"));
        assert_eq!(offered_qos_yaml(&[]), "");
        assert!(parse_offered_qos("").unwrap().is_empty());
    }

    #[test]
    fn durations_convert() {
        assert_eq!(RosDuration::from_nanos(None), RosDuration::INFINITE);
        assert_eq!(
            RosDuration::from_nanos(Some(1_500_000_000)),
            RosDuration {
                sec: 1,
                nsec: 500_000_000
            }
        );
        assert_eq!(
            RosDuration::from_nanos(Some(u64::MAX)),
            RosDuration::INFINITE
        );
    }
}
