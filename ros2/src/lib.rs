//! ROS 2 over rmw_zenoh, without zenoh: everything a Cairn process needs to be a ROS 2 node on
//! an rmw_zenoh network, as pure functions from and to key expressions, payload bytes and
//! attachment bytes. The zenoh session stays in `cairn-transport`.
//!
//! - [`msg`]: the ROS 2 message types (serde structs in ROS field order), each a [`Message`]
//!   with its ROS and DDS type names, its RIHS01 type hash and its field rules.
//! - [`encode`] / [`decode`]: CDR payloads with the encapsulation header, as rmw_zenoh
//!   publishes them; [`decode`] bounds sizes ([`Limits`]), refuses NaN and infinities where
//!   they mean nothing, and never panics on garbage.
//! - [`keys`]: data keys (`<domain>/<topic>/<dds type>/<hash>`) and `@ros2_lv` liveliness
//!   tokens for nodes, publishers and subscriptions, built and parsed.
//! - [`qos`]: QoS profiles and the compact QoS string of tokens.
//! - [`Attachment`] and [`Gid`]: the 33-byte attachment of every publication and the entity
//!   ids it carries.
//!
//! Formats match rmw_zenoh 0.2.5+ on Jazzy and 0.6+ on Kilted (README: what Humble does
//! differently).

mod attachment;
mod cdr;
mod error;
pub mod keys;
pub mod msg;
pub mod qos;

pub use attachment::{Attachment, Gid};
pub use cdr::{ENCAPSULATION_CDR_LE, Limits, Message, decode, encode, encode_checked};
pub use error::{Error, Path, Problem};
