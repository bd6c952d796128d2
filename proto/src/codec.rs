//! Encoding, and decoding that validates: the only way bytes from outside become messages.

use std::ops::Deref;

use prost::Message;

use crate::keys::{self, Key};
use crate::v1::{Header, VersionProbe};
use crate::{MIN_SUPPORTED_VERSION, MessageKind, PROTOCOL_VERSION, ProtoError};

/// A top-level message of the contract.
pub trait WireMessage: Message + Default + Clone + PartialEq {
    /// Which message this is.
    const KIND: MessageKind;

    /// The common header (absent only in a broken message).
    fn header(&self) -> Option<&Header>;

    /// The robot a robot-scoped message is about or comes from (`robot`, `layer`, `holder` or
    /// `requester`), compared with the key's robot id by [`decode_at`]. `None` for fleet-wide
    /// messages.
    fn subject(&self) -> Option<u32>;

    /// Checks every documented rule of the message (see the `.proto` comments and
    /// [`crate::limits`]), including the header's version.
    fn validate(&self) -> Result<(), ProtoError>;
}

/// A message that passed [`WireMessage::validate`]. Dereferences to the message.
#[derive(Debug, Clone, PartialEq)]
pub struct Validated<M>(M);

impl<M: WireMessage> Validated<M> {
    /// Validates a message built in process (e.g. before publishing it).
    pub fn new(msg: M) -> Result<Self, ProtoError> {
        msg.validate()?;
        Ok(Validated(msg))
    }

    /// The message.
    pub fn into_inner(self) -> M {
        self.0
    }
}

impl<M> Deref for Validated<M> {
    type Target = M;
    fn deref(&self) -> &M {
        &self.0
    }
}

impl<M> AsRef<M> for Validated<M> {
    fn as_ref(&self) -> &M {
        &self.0
    }
}

/// Encodes a message as protobuf bytes (no validation: see [`encode_checked`]).
pub fn encode<M: WireMessage>(msg: &M) -> Vec<u8> {
    msg.encode_to_vec()
}

/// Validates, then encodes; also refuses a message whose encoding exceeds its kind's payload
/// limit, so a publisher never sends what every receiver would reject.
pub fn encode_checked<M: WireMessage>(msg: &M) -> Result<Vec<u8>, ProtoError> {
    msg.validate()?;
    let bytes = msg.encode_to_vec();
    check_size(M::KIND, bytes.len())?;
    Ok(bytes)
}

/// Reads only the header of a message of kind `kind` and checks its protocol version. Works on
/// messages from any protocol version, because field 1 of every message is the header forever.
pub fn probe(kind: MessageKind, bytes: &[u8]) -> Result<Header, ProtoError> {
    check_size(kind, bytes.len())?;
    let probe =
        VersionProbe::decode(bytes).map_err(|source| ProtoError::Malformed { kind, source })?;
    let header = probe.header.unwrap_or_default();
    check_version(header.protocol_version)?;
    Ok(header)
}

/// Decodes and validates a message of type `M`: size limit first (nothing parsed when too big),
/// then the protocol version (so a newer peer's message is `bad_version`, not garbage), then the
/// protobuf encoding, then every field rule.
pub fn decode<M: WireMessage>(bytes: &[u8]) -> Result<Validated<M>, ProtoError> {
    probe(M::KIND, bytes)?;
    let msg = M::decode(bytes).map_err(|source| ProtoError::Malformed {
        kind: M::KIND,
        source,
    })?;
    msg.validate()?;
    Ok(Validated(msg))
}

/// [`decode`], plus the key checks: `key` must be a Cairn key on which `M` travels, and when the
/// key names a robot that the message must be about, the payload's subject must be that robot
/// (anything else is rejected as `spoofed`).
pub fn decode_at<M: WireMessage>(key: &str, bytes: &[u8]) -> Result<Validated<M>, ProtoError> {
    let parsed = keys::parse(key)?;
    if !parsed.payloads().contains(&M::KIND) {
        return Err(ProtoError::WrongKey {
            kind: M::KIND,
            key: key.to_owned(),
        });
    }
    let msg = decode::<M>(bytes)?;
    if let Key::Robot { robot, topic, .. } = parsed
        && topic.binds_subject()
    {
        let payload_robot = msg.subject().unwrap_or(u32::MAX);
        if payload_robot != robot {
            return Err(ProtoError::Spoofed {
                kind: M::KIND,
                key_robot: robot,
                payload_robot,
            });
        }
    }
    Ok(msg)
}

pub(crate) fn check_size(kind: MessageKind, len: usize) -> Result<(), ProtoError> {
    let max = kind.max_payload();
    if len > max {
        return Err(ProtoError::Oversized { kind, len, max });
    }
    Ok(())
}

pub(crate) fn check_version(got: u32) -> Result<(), ProtoError> {
    if (MIN_SUPPORTED_VERSION..=PROTOCOL_VERSION).contains(&got) {
        Ok(())
    } else {
        Err(ProtoError::BadVersion {
            got,
            min: MIN_SUPPORTED_VERSION,
            max: PROTOCOL_VERSION,
        })
    }
}

/// Any message of the contract, for processes that handle several kinds on one path (recorders,
/// viewers, fault injectors).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum AnyMessage {
    /// An odometry message.
    Odometry(crate::v1::Odometry),
    /// A laser scan.
    LaserScan(crate::v1::LaserScan),
    /// A velocity command.
    VelocityCommand(crate::v1::VelocityCommand),
    /// A pose estimate.
    PoseEstimate(crate::v1::PoseEstimate),
    /// A robot status.
    RobotStatus(crate::v1::RobotStatus),
    /// A map tile.
    TileDelta(crate::v1::TileDelta),
    /// A map digest.
    MapDigest(crate::v1::MapDigest),
    /// A tile request.
    TileRequest(crate::v1::TileRequest),
    /// A bid report.
    BidReport(crate::v1::BidReport),
    /// An assignment.
    Assignment(crate::v1::Assignment),
    /// An intent.
    Intent(crate::v1::Intent),
    /// Simulator ground truth.
    GroundTruth(crate::v1::GroundTruth),
}

impl AnyMessage {
    /// The message's kind.
    pub fn kind(&self) -> MessageKind {
        match self {
            AnyMessage::Odometry(_) => MessageKind::Odometry,
            AnyMessage::LaserScan(_) => MessageKind::LaserScan,
            AnyMessage::VelocityCommand(_) => MessageKind::VelocityCommand,
            AnyMessage::PoseEstimate(_) => MessageKind::PoseEstimate,
            AnyMessage::RobotStatus(_) => MessageKind::RobotStatus,
            AnyMessage::TileDelta(_) => MessageKind::TileDelta,
            AnyMessage::MapDigest(_) => MessageKind::MapDigest,
            AnyMessage::TileRequest(_) => MessageKind::TileRequest,
            AnyMessage::BidReport(_) => MessageKind::BidReport,
            AnyMessage::Assignment(_) => MessageKind::Assignment,
            AnyMessage::Intent(_) => MessageKind::Intent,
            AnyMessage::GroundTruth(_) => MessageKind::GroundTruth,
        }
    }

    /// The protobuf encoding.
    pub fn encode(&self) -> Vec<u8> {
        match self {
            AnyMessage::Odometry(m) => encode(m),
            AnyMessage::LaserScan(m) => encode(m),
            AnyMessage::VelocityCommand(m) => encode(m),
            AnyMessage::PoseEstimate(m) => encode(m),
            AnyMessage::RobotStatus(m) => encode(m),
            AnyMessage::TileDelta(m) => encode(m),
            AnyMessage::MapDigest(m) => encode(m),
            AnyMessage::TileRequest(m) => encode(m),
            AnyMessage::BidReport(m) => encode(m),
            AnyMessage::Assignment(m) => encode(m),
            AnyMessage::Intent(m) => encode(m),
            AnyMessage::GroundTruth(m) => encode(m),
        }
    }
}

/// [`decode`] for a kind known only at run time (e.g. from the zenoh encoding's schema via
/// [`MessageKind::from_content_type`]).
pub fn decode_any(kind: MessageKind, bytes: &[u8]) -> Result<AnyMessage, ProtoError> {
    use crate::v1;
    Ok(match kind {
        MessageKind::Odometry => AnyMessage::Odometry(decode::<v1::Odometry>(bytes)?.into_inner()),
        MessageKind::LaserScan => {
            AnyMessage::LaserScan(decode::<v1::LaserScan>(bytes)?.into_inner())
        }
        MessageKind::VelocityCommand => {
            AnyMessage::VelocityCommand(decode::<v1::VelocityCommand>(bytes)?.into_inner())
        }
        MessageKind::PoseEstimate => {
            AnyMessage::PoseEstimate(decode::<v1::PoseEstimate>(bytes)?.into_inner())
        }
        MessageKind::RobotStatus => {
            AnyMessage::RobotStatus(decode::<v1::RobotStatus>(bytes)?.into_inner())
        }
        MessageKind::TileDelta => {
            AnyMessage::TileDelta(decode::<v1::TileDelta>(bytes)?.into_inner())
        }
        MessageKind::MapDigest => {
            AnyMessage::MapDigest(decode::<v1::MapDigest>(bytes)?.into_inner())
        }
        MessageKind::TileRequest => {
            AnyMessage::TileRequest(decode::<v1::TileRequest>(bytes)?.into_inner())
        }
        MessageKind::BidReport => {
            AnyMessage::BidReport(decode::<v1::BidReport>(bytes)?.into_inner())
        }
        MessageKind::Assignment => {
            AnyMessage::Assignment(decode::<v1::Assignment>(bytes)?.into_inner())
        }
        MessageKind::Intent => AnyMessage::Intent(decode::<v1::Intent>(bytes)?.into_inner()),
        MessageKind::GroundTruth => {
            AnyMessage::GroundTruth(decode::<v1::GroundTruth>(bytes)?.into_inner())
        }
    })
}
