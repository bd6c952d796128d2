//! The crate's one error type.

use std::fmt;

/// Everything that can go wrong turning bytes into ROS 2 messages, keys or attachments and back.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
pub enum Error {
    /// The payload is larger than [`crate::Limits::max_payload_bytes`] (checked before parsing).
    #[error("payload of {len} bytes exceeds the limit of {max} bytes")]
    Oversized {
        /// Payload length in bytes.
        len: usize,
        /// The configured limit in bytes.
        max: usize,
    },
    /// Fewer than the 4 bytes of the CDR encapsulation header.
    #[error("payload of {len} bytes is shorter than the 4-byte CDR encapsulation header")]
    NoEncapsulation {
        /// Payload length in bytes.
        len: usize,
    },
    /// An encapsulation identifier other than CDR_LE (`00 01`) or CDR_BE (`00 00`), e.g. XCDR2
    /// or a parameter list, which ROS 2 messages over rmw_zenoh never use.
    #[error("unsupported CDR encapsulation {0:02x?} (expected 00 01 or 00 00)")]
    Encapsulation([u8; 2]),
    /// The body is not a CDR encoding of the message (truncated, bad boolean, bad UTF-8, …).
    #[error("malformed CDR: {0}")]
    Malformed(String),
    /// Bytes after the message that are not up to 3 bytes of zero padding.
    #[error("{count} unexpected bytes after the message")]
    TrailingBytes {
        /// How many bytes follow the message.
        count: usize,
    },
    /// A field breaks a rule of its message (see [`Problem`]).
    #[error("{field}: {problem}")]
    Invalid {
        /// Dotted path of the field, e.g. `LaserScan.header.frame_id`.
        field: String,
        /// What is wrong with it.
        problem: Problem,
    },
    /// The serializer refused the message (a sequence longer than `u32::MAX`, …).
    #[error("cannot encode: {0}")]
    Encode(String),
    /// A topic, namespace, node name, zenoh id or other key component is not acceptable.
    #[error("bad {what} {value:?}: {reason}")]
    BadName {
        /// Which component (`topic`, `namespace`, `node name`, `zenoh id`, …).
        what: &'static str,
        /// The offending value.
        value: String,
        /// Why it was refused.
        reason: &'static str,
    },
    /// A liveliness token key expression that rmw_zenoh would not have produced.
    #[error("bad liveliness token {key:?}: {reason}")]
    BadToken {
        /// The key expression.
        key: String,
        /// Why it was refused.
        reason: String,
    },
    /// A QoS string of a liveliness token that does not parse.
    #[error("bad QoS string {value:?}: {reason}")]
    BadQos {
        /// The QoS component of the token.
        value: String,
        /// Why it was refused.
        reason: &'static str,
    },
    /// An attachment that is not the 33-byte rmw_zenoh layout.
    #[error("bad attachment: {0}")]
    BadAttachment(&'static str),
}

/// What is wrong with a field that decoded fine as CDR.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Problem {
    /// NaN or ±inf where a finite number is required.
    NonFinite,
    /// A value outside its documented range.
    OutOfRange(String),
    /// A string or sequence longer than the configured limit.
    TooLong {
        /// Its length (bytes for strings, elements for sequences).
        len: usize,
        /// The limit.
        max: usize,
    },
    /// A string containing a NUL character, which CDR strings cannot carry.
    Nul,
    /// Fields that contradict each other (a grid whose cell count is not width × height, …).
    Inconsistent(String),
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::NonFinite => write!(f, "not finite"),
            Problem::OutOfRange(why) => write!(f, "out of range: {why}"),
            Problem::TooLong { len, max } => write!(f, "length {len} exceeds the limit of {max}"),
            Problem::Nul => write!(f, "contains a NUL character"),
            Problem::Inconsistent(why) => write!(f, "inconsistent: {why}"),
        }
    }
}

/// A field's position inside a message, built on the stack while validating, and rendered into
/// a string only when a field is refused.
#[derive(Debug, Clone, Copy)]
pub struct Path<'a> {
    parent: Option<&'a Path<'a>>,
    name: &'a str,
}

impl<'a> Path<'a> {
    /// The root of a message, named after its type (`LaserScan`).
    pub fn root(name: &'a str) -> Self {
        Self { parent: None, name }
    }

    /// A field below this one.
    pub fn field(&'a self, name: &'a str) -> Path<'a> {
        Path {
            parent: Some(self),
            name,
        }
    }

    /// An [`Error::Invalid`] for this field.
    pub fn invalid(&self, problem: Problem) -> Error {
        Error::Invalid {
            field: self.to_string(),
            problem,
        }
    }
}

impl fmt::Display for Path<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(parent) = self.parent {
            write!(f, "{parent}.")?;
        }
        f.write_str(self.name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_render_dotted() {
        let root = Path::root("Odometry");
        let pose = root.field("pose");
        let x = pose.field("x");
        assert_eq!(x.to_string(), "Odometry.pose.x");
        assert_eq!(
            x.invalid(Problem::NonFinite).to_string(),
            "Odometry.pose.x: not finite"
        );
    }
}
