//! How the byte-level targets read their input, and the inverse (for the seed corpus).
//!
//! # `decode_at`
//!
//! `[kind, mode, ...]`: `kind` picks `MessageKind::ALL[kind % 12]`.
//!
//! - `mode & 0x80 != 0` (raw key): `[kind, mode, len, key bytes (len, lossy UTF-8), payload]`.
//! - otherwise (built key): `[kind, mode, id_lo, id_hi, topic, payload]`; the robot or
//!   coordinator id is the little-endian `u16`, the fleet `FLEETS[(mode >> 3) & 3]` (the last
//!   one is invalid), the shape `mode & 7`:
//!   0 the kind's own key (`robot/<id>/<its topic>`, `coord/assignment` or `sim/truth`; `topic`
//!   bit 0 picks `localization` over `pose` and `map/pull` over `map/tiles`),
//!   1 `robot/<id>/<RobotTopic::ALL[topic % 11]>`, 2 `coord/assignment`, 3 `sim/truth`,
//!   4 `alive/robot/<id>`, 5 `alive/coord/<id>`, 6 `robot/<id>/map/pull`,
//!   7 a wildcard (`robot/*/<topic>` or `**`).
//!
//! # `tile_apply`
//!
//! `[config, record*]`, a record being `[flags, len_lo, len_hi, payload (len bytes)]` (a short
//! last record takes what is left). `config & 0x80`: default `MapLimits`; otherwise at most
//! `1 + (config & 3)` robots and `1 + ((config >> 2) & 15)` layer tiles. A record's key is
//! `cairn/f/robot/<flags >> 1>/map/tiles`, or `.../map/pull` when `flags & 1`.

use cairn_core::occupancy::MapLimits;
use cairn_proto::MessageKind;
use cairn_proto::keys::RobotTopic;

/// The fleet names a built key uses (the last is not a valid fleet name).
pub const FLEETS: [&str; 4] = ["f", "fleet-1", "abcdefghijklmnopqrstuvwxyz-_0123", "Bad!"];

/// What a `decode_at` input stands for.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyed<'a> {
    /// The message kind to decode as.
    pub kind: MessageKind,
    /// The key it arrived on.
    pub key: String,
    /// The payload.
    pub payload: &'a [u8],
}

/// The topic a robot-scoped kind is published on (`alt` picks the second one where there are
/// two), or `None` for the fleet-wide kinds.
pub fn own_topic(kind: MessageKind, alt: bool) -> Option<RobotTopic> {
    Some(match kind {
        MessageKind::Odometry => RobotTopic::Odom,
        MessageKind::LaserScan => RobotTopic::Scan,
        MessageKind::VelocityCommand => RobotTopic::CmdVel,
        MessageKind::PoseEstimate if alt => RobotTopic::Localization,
        MessageKind::PoseEstimate => RobotTopic::Pose,
        MessageKind::RobotStatus => RobotTopic::Status,
        MessageKind::TileDelta if alt => RobotTopic::MapPull,
        MessageKind::TileDelta => RobotTopic::MapTiles,
        MessageKind::MapDigest => RobotTopic::MapDigest,
        MessageKind::TileRequest => RobotTopic::MapPull,
        MessageKind::BidReport => RobotTopic::Bid,
        MessageKind::Intent => RobotTopic::Intent,
        MessageKind::Assignment | MessageKind::GroundTruth => return None,
    })
}

/// Splits a `decode_at` input (see the module docs).
pub fn split_keyed(data: &[u8]) -> Option<Keyed<'_>> {
    let (&k, rest) = data.split_first()?;
    let kind = MessageKind::ALL[usize::from(k) % MessageKind::ALL.len()];
    let (&mode, rest) = rest.split_first()?;
    if mode & 0x80 != 0 {
        let (&len, rest) = rest.split_first()?;
        let len = usize::from(len).min(rest.len());
        let (key, payload) = rest.split_at(len);
        let key = String::from_utf8_lossy(key).into_owned();
        return Some(Keyed { kind, key, payload });
    }
    if rest.len() < 3 {
        return None;
    }
    let id = u16::from_le_bytes([rest[0], rest[1]]);
    let topic = rest[2];
    let payload = &rest[3..];
    let fleet = FLEETS[usize::from((mode >> 3) & 3)];
    let robot_topic = RobotTopic::ALL[usize::from(topic) % RobotTopic::ALL.len()];
    let key = match mode & 7 {
        0 => match (own_topic(kind, topic & 1 == 1), kind) {
            (Some(t), _) => format!("cairn/{fleet}/robot/{id}/{}", t.suffix()),
            (None, MessageKind::Assignment) => format!("cairn/{fleet}/coord/assignment"),
            (None, _) => format!("cairn/{fleet}/sim/truth"),
        },
        1 => format!("cairn/{fleet}/robot/{id}/{}", robot_topic.suffix()),
        2 => format!("cairn/{fleet}/coord/assignment"),
        3 => format!("cairn/{fleet}/sim/truth"),
        4 => format!("cairn/{fleet}/alive/robot/{id}"),
        5 => format!("cairn/{fleet}/alive/coord/{id}"),
        6 => format!("cairn/{fleet}/robot/{id}/map/pull"),
        _ if topic & 1 == 0 => format!("cairn/{fleet}/robot/*/{}", robot_topic.suffix()),
        _ => format!("cairn/{fleet}/**"),
    };
    Some(Keyed { kind, key, payload })
}

/// A `decode_at` input on the kind's own key in fleet `f` (shape 0).
pub fn keyed_own(kind: MessageKind, id: u16, alt: bool, payload: &[u8]) -> Vec<u8> {
    let k = MessageKind::ALL.iter().position(|&x| x == kind).unwrap() as u8;
    let mut out = vec![k, 0];
    out.extend_from_slice(&id.to_le_bytes());
    out.push(u8::from(alt));
    out.extend_from_slice(payload);
    out
}

/// A `decode_at` input with a raw key.
pub fn keyed_raw(kind: MessageKind, key: &str, payload: &[u8]) -> Vec<u8> {
    let k = MessageKind::ALL.iter().position(|&x| x == kind).unwrap() as u8;
    let key = &key.as_bytes()[..key.len().min(255)];
    let mut out = vec![k, 0x80, key.len() as u8];
    out.extend_from_slice(key);
    out.extend_from_slice(payload);
    out
}

/// One `tile_apply` record.
#[derive(Debug, Clone, PartialEq)]
pub struct TileRecord<'a> {
    /// The key the tile arrived on.
    pub key: String,
    /// The payload.
    pub payload: &'a [u8],
}

/// The map limits of a `tile_apply` config byte.
pub fn tile_limits(config: u8) -> MapLimits {
    if config & 0x80 != 0 {
        MapLimits::default()
    } else {
        MapLimits {
            max_robots: 1 + usize::from(config & 3),
            max_layer_tiles: 1 + usize::from((config >> 2) & 15),
            // Bit 6: a small extent (±2 tiles), so refusals at the edge are exercised too.
            max_tile: if config & 0x40 != 0 {
                2
            } else {
                cairn_core::occupancy::MAX_TILE_COORD
            },
        }
    }
}

/// Splits a `tile_apply` input into its config byte and records.
pub fn split_tiles(data: &[u8]) -> Option<(u8, Vec<TileRecord<'_>>)> {
    let (&config, mut rest) = data.split_first()?;
    let mut out = Vec::new();
    while rest.len() >= 3 {
        let flags = rest[0];
        let len = usize::from(u16::from_le_bytes([rest[1], rest[2]]));
        let body = &rest[3..];
        let len = len.min(body.len());
        let topic = if flags & 1 == 1 {
            "map/pull"
        } else {
            "map/tiles"
        };
        out.push(TileRecord {
            key: format!("cairn/f/robot/{}/{topic}", flags >> 1),
            payload: &body[..len],
        });
        rest = &body[len..];
    }
    Some((config, out))
}

/// Appends a `tile_apply` record for a tile of `robot` (< 128) on its `map/tiles` key, or on
/// `map/pull` when `pull`.
pub fn push_tile_record(out: &mut Vec<u8>, robot: u8, pull: bool, payload: &[u8]) {
    assert!(robot < 128 && payload.len() <= usize::from(u16::MAX));
    out.push((robot << 1) | u8::from(pull));
    out.extend_from_slice(&(payload.len() as u16).to_le_bytes());
    out.extend_from_slice(payload);
}
