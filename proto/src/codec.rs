//! Encoding, and decoding that validates: the only way bytes from outside become messages.

use std::ops::Deref;

use prost::Message;

use crate::keys::{self, Key};
use crate::kind::for_each_kind;
use crate::v1::{Header, VersionProbe};
use crate::{MIN_SUPPORTED_VERSION, MessageKind, PROTOCOL_VERSION, ProtoError};

/// The common header every top-level message of the contract starts with.
pub trait HasHeader {
    /// The header (absent only in a broken message).
    fn header(&self) -> Option<&Header>;

    /// Sets the header (publishers stamp each message just before it leaves).
    fn set_header(&mut self, header: Header);
}

macro_rules! has_header {
    ($($t:ident $doc:literal),* $(,)?) => {$(
        impl HasHeader for crate::v1::$t {
            fn header(&self) -> Option<&Header> {
                self.header.as_ref()
            }
            fn set_header(&mut self, header: Header) {
                self.header = Some(header);
            }
        }
    )*};
}

for_each_kind!(has_header);

/// A top-level message of the contract.
pub trait WireMessage: Message + Default + Clone + PartialEq + HasHeader {
    /// Which message this is.
    const KIND: MessageKind;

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

macro_rules! any_message {
    ($($k:ident $doc:literal),* $(,)?) => {
        /// Any message of the contract, for processes that handle several kinds on one path
        /// (recorders, viewers, fault injectors).
        #[derive(Debug, Clone, PartialEq)]
        #[allow(clippy::large_enum_variant)]
        pub enum AnyMessage {
            $(
                #[doc = $doc]
                $k(crate::v1::$k),
            )*
        }

        impl AnyMessage {
            /// The message's kind.
            pub fn kind(&self) -> MessageKind {
                match self {
                    $(AnyMessage::$k(_) => MessageKind::$k,)*
                }
            }

            /// The protobuf encoding.
            pub fn encode(&self) -> Vec<u8> {
                match self {
                    $(AnyMessage::$k(m) => encode(m),)*
                }
            }

            /// Decodes the protobuf encoding without validating it: only for tools that must
            /// handle broken messages on purpose (the fault runner's mutated replays).
            /// Everything that accepts input uses [`decode_any`].
            pub fn decode_unvalidated(
                kind: MessageKind,
                bytes: &[u8],
            ) -> Result<AnyMessage, prost::DecodeError> {
                Ok(match kind {
                    $(MessageKind::$k => AnyMessage::$k(crate::v1::$k::decode(bytes)?),)*
                })
            }
        }

        impl HasHeader for AnyMessage {
            fn header(&self) -> Option<&Header> {
                match self {
                    $(AnyMessage::$k(m) => m.header(),)*
                }
            }
            fn set_header(&mut self, header: Header) {
                match self {
                    $(AnyMessage::$k(m) => m.set_header(header),)*
                }
            }
        }

        /// [`decode`] for a kind known only at run time (e.g. from the zenoh encoding's schema
        /// via [`MessageKind::from_content_type`]).
        pub fn decode_any(kind: MessageKind, bytes: &[u8]) -> Result<AnyMessage, ProtoError> {
            Ok(match kind {
                $(MessageKind::$k => AnyMessage::$k(decode::<crate::v1::$k>(bytes)?.into_inner()),)*
            })
        }
    };
}

for_each_kind!(any_message);
