//! ROS 2 QoS profiles, rmw_zenoh's defaults, and the compact QoS string of liveliness tokens
//! (`qos_to_keyexpr` / `keyexpr_to_qos` in rmw_zenoh's `liveliness_utils.cpp`).
//!
//! The enum values are those of `rmw/types.h`; they appear as decimal numbers in the string.

use crate::error::Error;

/// `rmw_qos_reliability_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum Reliability {
    /// Let the middleware decide (rmw_zenoh: reliable).
    SystemDefault = 0,
    /// Delivery retried until acknowledged.
    Reliable = 1,
    /// Samples may be lost.
    BestEffort = 2,
    /// Unknown.
    Unknown = 3,
    /// Match the other side (Iron and later).
    BestAvailable = 4,
}

/// `rmw_qos_durability_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum Durability {
    /// Let the middleware decide (rmw_zenoh: volatile).
    SystemDefault = 0,
    /// Late joiners get the last `depth` samples (map_server's `/map`, `/tf_static`).
    TransientLocal = 1,
    /// Only subscribers present at publication time get a sample.
    Volatile = 2,
    /// Unknown.
    Unknown = 3,
    /// Match the other side (Iron and later).
    BestAvailable = 4,
}

/// `rmw_qos_history_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum History {
    /// Let the middleware decide (rmw_zenoh: keep last).
    SystemDefault = 0,
    /// Keep the last `depth` samples.
    KeepLast = 1,
    /// Keep everything.
    KeepAll = 2,
    /// Unknown.
    Unknown = 3,
}

/// `rmw_qos_liveliness_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(u8)]
pub enum Liveliness {
    /// Let the middleware decide (rmw_zenoh: automatic).
    SystemDefault = 0,
    /// Asserted by the middleware.
    Automatic = 1,
    /// Deprecated; rmw_zenoh's token parser does not accept it.
    ManualByNode = 2,
    /// Asserted by publishing.
    ManualByTopic = 3,
    /// Unknown.
    Unknown = 4,
    /// Match the other side (Iron and later).
    BestAvailable = 5,
}

/// `rmw_time_t`: seconds and nanoseconds, both unsigned 64-bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct RmwDuration {
    /// Seconds.
    pub sec: u64,
    /// Nanoseconds.
    pub nsec: u64,
}

impl RmwDuration {
    /// `RMW_DURATION_UNSPECIFIED` (also `RMW_QOS_DEADLINE_DEFAULT` and the other defaults).
    pub const UNSPECIFIED: Self = Self { sec: 0, nsec: 0 };
    /// `RMW_DURATION_INFINITE`: `{9223372036, 854775807}`.
    pub const INFINITE: Self = Self {
        sec: 9_223_372_036,
        nsec: 854_775_807,
    };
}

/// `rmw_qos_profile_t` without `avoid_ros_namespace_conventions` (not part of the token).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Qos {
    /// History.
    pub history: History,
    /// Depth of the history (samples).
    pub depth: u64,
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// Deadline.
    pub deadline: RmwDuration,
    /// Lifespan.
    pub lifespan: RmwDuration,
    /// Liveliness.
    pub liveliness: Liveliness,
    /// Liveliness lease duration.
    pub liveliness_lease_duration: RmwDuration,
}

impl Qos {
    /// rmw_zenoh's default profile (`qos.cpp`), the reference the QoS string is relative to:
    /// keep last 42, reliable, volatile, infinite deadline, lifespan and lease, automatic.
    pub const RMW_ZENOH_DEFAULT: Self = Self {
        history: History::KeepLast,
        depth: 42,
        reliability: Reliability::Reliable,
        durability: Durability::Volatile,
        deadline: RmwDuration::INFINITE,
        lifespan: RmwDuration::INFINITE,
        liveliness: Liveliness::Automatic,
        liveliness_lease_duration: RmwDuration::INFINITE,
    };

    /// `rmw_qos_profile_default` (rclcpp's `QoS(10)`): keep last 10, reliable, volatile, the
    /// rest system defaults. Its token string is `::,10:,:,:,,`.
    pub const fn ros_default() -> Self {
        Self {
            history: History::KeepLast,
            depth: 10,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: RmwDuration::UNSPECIFIED,
            lifespan: RmwDuration::UNSPECIFIED,
            liveliness: Liveliness::SystemDefault,
            liveliness_lease_duration: RmwDuration::UNSPECIFIED,
        }
    }

    /// `rmw_qos_profile_sensor_data` (rclcpp's `SensorDataQoS`): keep last 5, best effort,
    /// volatile. What laser and odometry drivers publish with.
    pub const fn sensor_data() -> Self {
        Self {
            depth: 5,
            reliability: Reliability::BestEffort,
            ..Self::ros_default()
        }
    }

    /// What Nav2's map_server publishes `/map` with: keep last 1, reliable, transient local.
    pub const fn map() -> Self {
        Self {
            depth: 1,
            durability: Durability::TransientLocal,
            ..Self::ros_default()
        }
    }

    /// tf2's static broadcaster (`/tf_static`): keep last 1, reliable, transient local.
    pub const fn tf_static() -> Self {
        Self::map()
    }

    /// tf2's dynamic broadcaster (`/tf`): keep last 100, reliable, volatile.
    pub const fn tf() -> Self {
        Self {
            depth: 100,
            ..Self::ros_default()
        }
    }

    /// The profile an rmw_zenoh entity actually gets (`QoS::best_available_qos`): system
    /// default policies replaced by rmw_zenoh's defaults, depth 0 by 42, and unspecified
    /// durations by infinite ones. Best-available policies are kept as they are, as rmw_zenoh
    /// keeps them. A profile with an unknown policy is refused, as rmw_zenoh refuses to create
    /// the entity (`QoS::is_supported`). Tokens carry this adapted profile.
    pub fn adapted(self) -> Result<Self, Error> {
        if self.history == History::Unknown
            || self.reliability == Reliability::Unknown
            || self.durability == Durability::Unknown
            || self.liveliness == Liveliness::Unknown
        {
            return Err(Error::BadQos {
                value: format!("{self:?}"),
                reason: "rmw_zenoh does not support UNKNOWN policies",
            });
        }
        let d = Self::RMW_ZENOH_DEFAULT;
        let mut q = self;
        if matches!(q.history, History::SystemDefault | History::Unknown) {
            q.history = d.history;
        }
        if q.depth == 0 {
            q.depth = d.depth;
        }
        if matches!(
            q.reliability,
            Reliability::SystemDefault | Reliability::Unknown
        ) {
            q.reliability = d.reliability;
        }
        if matches!(
            q.durability,
            Durability::SystemDefault | Durability::Unknown
        ) {
            q.durability = d.durability;
        }
        if q.deadline == RmwDuration::UNSPECIFIED {
            q.deadline = d.deadline;
        }
        if q.lifespan == RmwDuration::UNSPECIFIED {
            q.lifespan = d.lifespan;
        }
        if q.liveliness_lease_duration == RmwDuration::UNSPECIFIED {
            q.liveliness_lease_duration = d.liveliness_lease_duration;
        }
        if matches!(
            q.liveliness,
            Liveliness::SystemDefault | Liveliness::Unknown
        ) {
            q.liveliness = d.liveliness;
        }
        Ok(q)
    }

    /// The token's QoS component, exactly as `qos_to_keyexpr`: every field that equals
    /// [`Qos::RMW_ZENOH_DEFAULT`] is left empty, in the layout
    /// `R:D:H,depth:dl_s,dl_ns:ls_s,ls_ns:L,lease_s,lease_ns`. Call it on an
    /// [`adapted`](Qos::adapted) profile, as rmw_zenoh does.
    pub fn to_keyexpr(&self) -> String {
        let d = Self::RMW_ZENOH_DEFAULT;
        fn part<T: PartialEq>(out: &mut String, v: T, default: T, show: impl Fn(T) -> String) {
            if v != default {
                out.push_str(&show(v));
            }
        }
        let mut s = String::new();
        part(&mut s, self.reliability, d.reliability, |v| {
            (v as u8).to_string()
        });
        s.push(':');
        part(&mut s, self.durability, d.durability, |v| {
            (v as u8).to_string()
        });
        s.push(':');
        part(&mut s, self.history, d.history, |v| (v as u8).to_string());
        s.push(',');
        part(&mut s, self.depth, d.depth, |v| v.to_string());
        s.push(':');
        part(&mut s, self.deadline.sec, d.deadline.sec, |v| v.to_string());
        s.push(',');
        part(&mut s, self.deadline.nsec, d.deadline.nsec, |v| {
            v.to_string()
        });
        s.push(':');
        part(&mut s, self.lifespan.sec, d.lifespan.sec, |v| v.to_string());
        s.push(',');
        part(&mut s, self.lifespan.nsec, d.lifespan.nsec, |v| {
            v.to_string()
        });
        s.push(':');
        part(&mut s, self.liveliness, d.liveliness, |v| {
            (v as u8).to_string()
        });
        s.push(',');
        let lease = self.liveliness_lease_duration;
        part(&mut s, lease.sec, d.liveliness_lease_duration.sec, |v| {
            v.to_string()
        });
        s.push(',');
        part(&mut s, lease.nsec, d.liveliness_lease_duration.nsec, |v| {
            v.to_string()
        });
        s
    }

    /// Parses a token's QoS component as `keyexpr_to_qos` does: empty fields take
    /// [`Qos::RMW_ZENOH_DEFAULT`]'s value; policies must be values rmw_zenoh's tables know
    /// (reliability and durability 0..=3, history 0..=3, liveliness 0, 1, 3, 4, 5). Stricter
    /// than `strtoul` in one way: numbers are plain decimal digits only.
    pub fn from_keyexpr(s: &str) -> Result<Self, Error> {
        let bad = |reason| Error::BadQos {
            value: s.to_string(),
            reason,
        };
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() != 6 {
            return Err(bad("expected 6 ':'-separated parts"));
        }
        let sub = |p: &'static str, i: usize, n: usize| -> Result<Vec<&str>, Error> {
            let v: Vec<&str> = parts[i].split(',').collect();
            if v.len() == n { Ok(v) } else { Err(bad(p)) }
        };
        let history = sub("history needs 'policy,depth'", 2, 2)?;
        let deadline = sub("deadline needs 'sec,nsec'", 3, 2)?;
        let lifespan = sub("lifespan needs 'sec,nsec'", 4, 2)?;
        let liveliness = sub("liveliness needs 'policy,sec,nsec'", 5, 3)?;
        let d = Self::RMW_ZENOH_DEFAULT;
        let num = |v: &str, default: u64| -> Result<u64, Error> {
            if v.is_empty() {
                return Ok(default);
            }
            if !v.bytes().all(|b| b.is_ascii_digit()) {
                return Err(bad("a number is not decimal digits"));
            }
            v.parse()
                .map_err(|_| bad("a number does not fit in 64 bits"))
        };
        let policy = |v: &str| -> Result<Option<u64>, Error> {
            if v.is_empty() {
                Ok(None)
            } else {
                num(v, 0).map(Some)
            }
        };
        let reliability = match policy(parts[0])? {
            None => d.reliability,
            Some(0) => Reliability::SystemDefault,
            Some(1) => Reliability::Reliable,
            Some(2) => Reliability::BestEffort,
            Some(3) => Reliability::Unknown,
            Some(_) => return Err(bad("unknown reliability")),
        };
        let durability = match policy(parts[1])? {
            None => d.durability,
            Some(0) => Durability::SystemDefault,
            Some(1) => Durability::TransientLocal,
            Some(2) => Durability::Volatile,
            Some(3) => Durability::Unknown,
            Some(_) => return Err(bad("unknown durability")),
        };
        let history_policy = match policy(history[0])? {
            None => d.history,
            Some(0) => History::SystemDefault,
            Some(1) => History::KeepLast,
            Some(2) => History::KeepAll,
            Some(3) => History::Unknown,
            Some(_) => return Err(bad("unknown history")),
        };
        let liveliness_policy = match policy(liveliness[0])? {
            None => d.liveliness,
            Some(0) => Liveliness::SystemDefault,
            Some(1) => Liveliness::Automatic,
            Some(3) => Liveliness::ManualByTopic,
            Some(4) => Liveliness::Unknown,
            Some(5) => Liveliness::BestAvailable,
            Some(_) => return Err(bad("unknown liveliness")),
        };
        Ok(Self {
            history: history_policy,
            depth: num(history[1], d.depth)?,
            reliability,
            durability,
            deadline: RmwDuration {
                sec: num(deadline[0], d.deadline.sec)?,
                nsec: num(deadline[1], d.deadline.nsec)?,
            },
            lifespan: RmwDuration {
                sec: num(lifespan[0], d.lifespan.sec)?,
                nsec: num(lifespan[1], d.lifespan.nsec)?,
            },
            liveliness: liveliness_policy,
            liveliness_lease_duration: RmwDuration {
                sec: num(liveliness[1], d.liveliness_lease_duration.sec)?,
                nsec: num(liveliness[2], d.liveliness_lease_duration.nsec)?,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_md_examples() {
        // docs/design.md: the listener's subscription (depth 10) and talker's publisher (7).
        assert_eq!(
            Qos::ros_default().adapted().unwrap().to_keyexpr(),
            "::,10:,:,:,,"
        );
        let talker = Qos {
            depth: 7,
            ..Qos::ros_default()
        };
        assert_eq!(talker.adapted().unwrap().to_keyexpr(), "::,7:,:,:,,");
    }

    #[test]
    fn common_profiles() {
        assert_eq!(
            Qos::sensor_data().adapted().unwrap().to_keyexpr(),
            "2::,5:,:,:,,"
        );
        assert_eq!(Qos::map().adapted().unwrap().to_keyexpr(), ":1:,1:,:,:,,");
        assert_eq!(Qos::tf().adapted().unwrap().to_keyexpr(), "::,100:,:,:,,");
        assert_eq!(Qos::RMW_ZENOH_DEFAULT.to_keyexpr(), "::,:,:,:,,");
        let odd = Qos {
            history: History::KeepAll,
            deadline: RmwDuration { sec: 1, nsec: 5 },
            liveliness: Liveliness::ManualByTopic,
            liveliness_lease_duration: RmwDuration { sec: 2, nsec: 0 },
            ..Qos::ros_default()
        }
        .adapted()
        .unwrap();
        assert_eq!(odd.to_keyexpr(), "::2,10:1,5:,:3,2,0");
    }

    #[test]
    fn strings_parse_back() {
        for q in [
            Qos::ros_default(),
            Qos::sensor_data(),
            Qos::map(),
            Qos::tf(),
            Qos {
                history: History::KeepAll,
                deadline: RmwDuration { sec: 1, nsec: 5 },
                lifespan: RmwDuration { sec: 0, nsec: 9 },
                liveliness: Liveliness::ManualByTopic,
                liveliness_lease_duration: RmwDuration { sec: 2, nsec: 0 },
                ..Qos::ros_default()
            },
        ] {
            let q = q.adapted().unwrap();
            assert_eq!(Qos::from_keyexpr(&q.to_keyexpr()).unwrap(), q);
        }
    }

    #[test]
    fn unknown_policies_are_refused_as_rmw_zenoh_does() {
        let q = Qos {
            durability: Durability::Unknown,
            ..Qos::ros_default()
        };
        assert!(q.adapted().is_err());
        let q = Qos {
            liveliness: Liveliness::BestAvailable,
            ..Qos::ros_default()
        };
        assert_eq!(q.adapted().unwrap().liveliness, Liveliness::BestAvailable);
    }

    #[test]
    fn broken_strings_are_refused() {
        for s in [
            "",
            "::,10:,:,",
            "::,10:,:,:,",
            "9::,10:,:,:,,",
            ":9:,10:,:,:,,",
            "::9,10:,:,:,,",
            "::,x:,:,:,,",
            "::,-1:,:,:,,",
            "::,+1:,:,:,,",
            ":::,:,:,,",
            "::,10:,:,:2,,",
            "::,99999999999999999999:,:,:,,",
        ] {
            assert!(Qos::from_keyexpr(s).is_err(), "{s:?}");
        }
    }
}
