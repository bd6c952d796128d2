//! Decoding and validation errors, and the stable reasons processes count them by.

use std::fmt;

use thiserror::Error;

use crate::MessageKind;
use crate::keys::KeyError;

/// Why an input was rejected: a small, stable set, so that every process can count rejections per
/// reason and report them (e.g. in `RobotStatus.rejected`) under the same names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RejectReason {
    /// The payload is larger than its kind's limit ([`MessageKind::max_payload`]).
    Oversized,
    /// The bytes are not a protobuf encoding of the expected message.
    Malformed,
    /// The protocol version is missing or outside the supported range.
    BadVersion,
    /// A required field (a sub-message or a non-zero enum) is absent.
    MissingField,
    /// A float field that must be finite is NaN or infinite.
    NonFinite,
    /// A value lies outside its documented range.
    OutOfRange,
    /// An enum field holds a value this version does not define.
    UnknownEnum,
    /// A repeated field has more elements than its limit.
    TooMany,
    /// Fields disagree with each other (cell count vs tile size, duplicates, ordering).
    Inconsistent,
    /// The key expression is not a valid Cairn key.
    BadKey,
    /// The message kind does not belong on the key it arrived on.
    WrongKey,
    /// The robot named by the key and the robot the message is about differ.
    Spoofed,
    /// The sender's (incarnation, sequence number) was already accepted, is older than the
    /// receiver's reordering window, or comes from an earlier incarnation of the sender: a
    /// replay or a duplicate. Found by the receiving transport, not by decoding.
    Replayed,
    /// A time the receiver can check lies too far ahead of its own clock: an incarnation or an
    /// epoch beyond the receiver's wall clock plus the allowed skew, or a sensor stamp that jumps
    /// the sensor clock further than allowed without being confirmed. Found by the receiver.
    Future,
    /// The sender is not present: it holds no liveliness token (a robot that does not exist, or
    /// a coordinator nobody can see). Found by the receiver.
    Absent,
}

impl RejectReason {
    /// Every reason, in a fixed order.
    pub const ALL: [RejectReason; 15] = [
        RejectReason::Oversized,
        RejectReason::Malformed,
        RejectReason::BadVersion,
        RejectReason::MissingField,
        RejectReason::NonFinite,
        RejectReason::OutOfRange,
        RejectReason::UnknownEnum,
        RejectReason::TooMany,
        RejectReason::Inconsistent,
        RejectReason::BadKey,
        RejectReason::WrongKey,
        RejectReason::Spoofed,
        RejectReason::Replayed,
        RejectReason::Future,
        RejectReason::Absent,
    ];

    /// The stable snake_case name (what logs, metrics and `RejectCount.reason` use).
    pub fn as_str(self) -> &'static str {
        match self {
            RejectReason::Oversized => "oversized",
            RejectReason::Malformed => "malformed",
            RejectReason::BadVersion => "bad_version",
            RejectReason::MissingField => "missing_field",
            RejectReason::NonFinite => "non_finite",
            RejectReason::OutOfRange => "out_of_range",
            RejectReason::UnknownEnum => "unknown_enum",
            RejectReason::TooMany => "too_many",
            RejectReason::Inconsistent => "inconsistent",
            RejectReason::BadKey => "bad_key",
            RejectReason::WrongKey => "wrong_key",
            RejectReason::Spoofed => "spoofed",
            RejectReason::Replayed => "replayed",
            RejectReason::Future => "future",
            RejectReason::Absent => "absent",
        }
    }

    /// The reason with this name, if any.
    pub fn from_name(name: &str) -> Option<RejectReason> {
        RejectReason::ALL.into_iter().find(|r| r.as_str() == name)
    }
}

impl fmt::Display for RejectReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A rejected input. Field names are dotted paths into the message (`pose.yaw`,
/// `targets[].utility`).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ProtoError {
    /// The payload exceeds its kind's size limit; nothing was parsed.
    #[error("{kind} payload of {len} bytes exceeds the limit of {max} bytes")]
    Oversized {
        /// Expected message kind.
        kind: MessageKind,
        /// Payload length, bytes.
        len: usize,
        /// The limit, bytes.
        max: usize,
    },
    /// The bytes do not decode as the expected message.
    #[error("{kind} does not decode: {source}")]
    Malformed {
        /// Expected message kind.
        kind: MessageKind,
        /// prost's description.
        source: prost::DecodeError,
    },
    /// The header's protocol version is outside `min..=max` (0: no header).
    #[error("protocol version {got} is not supported (this build accepts {min}..={max})")]
    BadVersion {
        /// The version received.
        got: u32,
        /// Oldest accepted.
        min: u32,
        /// Newest accepted.
        max: u32,
    },
    /// A required field is absent.
    #[error("{kind}.{field} is required")]
    MissingField {
        /// Message kind.
        kind: MessageKind,
        /// Field path.
        field: &'static str,
    },
    /// A float that must be finite is not.
    #[error("{kind}.{field} must be finite")]
    NonFinite {
        /// Message kind.
        kind: MessageKind,
        /// Field path.
        field: &'static str,
    },
    /// A value lies outside its documented range.
    #[error("{kind}.{field} is out of range")]
    OutOfRange {
        /// Message kind.
        kind: MessageKind,
        /// Field path.
        field: &'static str,
    },
    /// An enum value this version does not define.
    #[error("{kind}.{field} has unknown enum value {value}")]
    UnknownEnum {
        /// Message kind.
        kind: MessageKind,
        /// Field path.
        field: &'static str,
        /// The raw value.
        value: i32,
    },
    /// A repeated field is longer than allowed.
    #[error("{kind}.{field} has {len} elements, more than the limit of {max}")]
    TooMany {
        /// Message kind.
        kind: MessageKind,
        /// Field path.
        field: &'static str,
        /// Elements received.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// Fields contradict each other.
    #[error("{kind}.{field}: {detail}")]
    Inconsistent {
        /// Message kind.
        kind: MessageKind,
        /// Field path.
        field: &'static str,
        /// What is wrong.
        detail: &'static str,
    },
    /// The key expression is not a Cairn key.
    #[error("bad key: {0}")]
    BadKey(#[from] KeyError),
    /// The message kind does not travel on this key.
    #[error("{kind} does not belong on key {key}")]
    WrongKey {
        /// The message kind decoded.
        kind: MessageKind,
        /// The key it arrived on.
        key: String,
    },
    /// Key and payload name different robots.
    #[error("{kind} on the key of robot {key_robot} is about robot {payload_robot}")]
    Spoofed {
        /// Message kind.
        kind: MessageKind,
        /// Robot id in the key.
        key_robot: u32,
        /// Robot id in the payload.
        payload_robot: u32,
    },
}

impl ProtoError {
    /// The stable reason to count this rejection under.
    pub fn reason(&self) -> RejectReason {
        match self {
            ProtoError::Oversized { .. } => RejectReason::Oversized,
            ProtoError::Malformed { .. } => RejectReason::Malformed,
            ProtoError::BadVersion { .. } => RejectReason::BadVersion,
            ProtoError::MissingField { .. } => RejectReason::MissingField,
            ProtoError::NonFinite { .. } => RejectReason::NonFinite,
            ProtoError::OutOfRange { .. } => RejectReason::OutOfRange,
            ProtoError::UnknownEnum { .. } => RejectReason::UnknownEnum,
            ProtoError::TooMany { .. } => RejectReason::TooMany,
            ProtoError::Inconsistent { .. } => RejectReason::Inconsistent,
            ProtoError::BadKey(_) => RejectReason::BadKey,
            ProtoError::WrongKey { .. } => RejectReason::WrongKey,
            ProtoError::Spoofed { .. } => RejectReason::Spoofed,
        }
    }
}

/// Counts rejected inputs per reason, for logs and `RobotStatus.rejected`. Iterates in
/// [`RejectReason`] order, so reports are deterministic.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RejectCounter {
    counts: std::collections::BTreeMap<RejectReason, u64>,
}

impl RejectCounter {
    /// No rejections yet.
    pub fn new() -> RejectCounter {
        RejectCounter::default()
    }

    /// Counts one rejection.
    pub fn record(&mut self, reason: RejectReason) {
        let n = self.counts.entry(reason).or_insert(0);
        *n = n.saturating_add(1);
    }

    /// Counts `n` rejected inputs for `reason` (e.g. totals kept elsewhere).
    pub fn add(&mut self, reason: RejectReason, n: u64) {
        if n > 0 {
            let c = self.counts.entry(reason).or_insert(0);
            *c = c.saturating_add(n);
        }
    }

    /// Counts one rejected input by its error's reason.
    pub fn record_error(&mut self, error: &ProtoError) {
        self.record(error.reason());
    }

    /// Rejections counted for `reason`.
    pub fn get(&self, reason: RejectReason) -> u64 {
        self.counts.get(&reason).copied().unwrap_or(0)
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.counts.values().fold(0u64, |a, &b| a.saturating_add(b))
    }

    /// Non-zero counts in reason order.
    pub fn iter(&self) -> impl Iterator<Item = (RejectReason, u64)> + '_ {
        self.counts.iter().map(|(&r, &n)| (r, n))
    }

    /// The counts as `RobotStatus.rejected` entries.
    pub fn to_wire(&self) -> Vec<crate::v1::RejectCount> {
        self.iter()
            .map(|(r, count)| crate::v1::RejectCount {
                reason: r.as_str().to_owned(),
                count,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counter_counts_per_reason_in_order() {
        let mut c = RejectCounter::new();
        c.record(RejectReason::Spoofed);
        c.record(RejectReason::Oversized);
        c.record_error(&ProtoError::BadVersion {
            got: 2,
            min: 1,
            max: 1,
        });
        c.record(RejectReason::Spoofed);
        assert_eq!(c.get(RejectReason::Spoofed), 2);
        assert_eq!(c.get(RejectReason::Malformed), 0);
        assert_eq!(c.total(), 4);
        let wire: Vec<(String, u64)> = c
            .to_wire()
            .into_iter()
            .map(|r| (r.reason, r.count))
            .collect();
        assert_eq!(
            wire,
            [
                ("oversized".to_owned(), 1),
                ("bad_version".to_owned(), 1),
                ("spoofed".to_owned(), 2)
            ]
        );
    }
}
