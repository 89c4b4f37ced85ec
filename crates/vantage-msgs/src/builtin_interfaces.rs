//! `builtin_interfaces`: Time and Duration.

use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::ros_type;

/// `builtin_interfaces/msg/Time`: seconds and nanoseconds since the Unix epoch.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds within the second, `0..1_000_000_000`.
    pub nanosec: u32,
}
ros_type!(
    Time,
    "builtin_interfaces/msg/Time",
    [("sec", "int32"), ("nanosec", "uint32")]
);

impl Time {
    /// The current system time.
    pub fn now() -> Self {
        Self::from(SystemTime::now())
    }

    /// Nanoseconds since the epoch.
    pub fn as_nanos(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }
}

impl From<SystemTime> for Time {
    /// Saturates outside the `i32` seconds range of the message (before 1901 or after
    /// January 2038): a clamped stamp is less surprising than a wrapped one.
    fn from(t: SystemTime) -> Self {
        match t.duration_since(UNIX_EPOCH) {
            Ok(d) => match i32::try_from(d.as_secs()) {
                Ok(sec) => Time {
                    sec,
                    nanosec: d.subsec_nanos(),
                },
                Err(_) => Time {
                    sec: i32::MAX,
                    nanosec: 999_999_999,
                },
            },
            Err(before) => {
                let d = before.duration();
                // -(s + n) = -(s + 1) + (1e9 - n) when n > 0.
                let (secs, nanos) = if d.subsec_nanos() == 0 {
                    (d.as_secs(), 0)
                } else {
                    (
                        d.as_secs().saturating_add(1),
                        1_000_000_000 - d.subsec_nanos(),
                    )
                };
                match i64::try_from(secs)
                    .ok()
                    .and_then(|s| i32::try_from(-s).ok())
                {
                    Some(sec) => Time {
                        sec,
                        nanosec: nanos,
                    },
                    None => Time {
                        sec: i32::MIN,
                        nanosec: 0,
                    },
                }
            }
        }
    }
}

/// `builtin_interfaces/msg/Duration`.
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Duration {
    /// Seconds (may be negative).
    pub sec: i32,
    /// Nanoseconds added to `sec`, `0..1_000_000_000`.
    pub nanosec: u32,
}
ros_type!(
    Duration,
    "builtin_interfaces/msg/Duration",
    [("sec", "int32"), ("nanosec", "uint32")]
);

impl From<std::time::Duration> for Duration {
    /// Saturates at `i32::MAX` seconds.
    fn from(d: std::time::Duration) -> Self {
        match i32::try_from(d.as_secs()) {
            Ok(sec) => Duration {
                sec,
                nanosec: d.subsec_nanos(),
            },
            Err(_) => Duration {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn system_time_converts_both_sides_of_the_epoch() {
        let t = UNIX_EPOCH + std::time::Duration::new(1_700_000_000, 123);
        assert_eq!(
            Time::from(t),
            Time {
                sec: 1_700_000_000,
                nanosec: 123
            }
        );
        let before = UNIX_EPOCH - std::time::Duration::new(1, 250_000_000);
        let tb = Time::from(before);
        assert_eq!(
            tb,
            Time {
                sec: -2,
                nanosec: 750_000_000
            }
        );
        assert_eq!(tb.as_nanos(), -1_250_000_000);
        let far = UNIX_EPOCH + std::time::Duration::from_secs(1 << 40);
        assert_eq!(Time::from(far).sec, i32::MAX);
    }

    #[test]
    fn duration_saturates() {
        let d = Duration::from(std::time::Duration::new(3, 5));
        assert_eq!(d, Duration { sec: 3, nanosec: 5 });
        assert_eq!(
            Duration::from(std::time::Duration::from_secs(u64::MAX)).sec,
            i32::MAX
        );
    }
}
