//! What must hold for every input of the decoders, accepted or not.

use std::fmt::Debug;

use cairn_proto::keys::{self, Key};
use cairn_proto::v1::{self, CellEncoding};
use cairn_proto::{
    Beam, MessageKind, ProtoError, RejectCounter, RejectReason, WireMessage, decode, decode_any,
    decode_at, encode, encode_checked, probe,
};
use prost::Message;

/// Every rejection is counted under a stable reason that a `RobotStatus` can carry.
fn check_error(e: &ProtoError) {
    let reason = e.reason();
    let name = reason.as_str();
    assert!(!name.is_empty() && name.len() <= cairn_proto::limits::MAX_REASON_LEN);
    let _ = e.to_string();
    let mut counter = RejectCounter::new();
    counter.record_error(e);
    counter.record(RejectReason::Malformed);
    let status = v1::RobotStatus {
        header: Some(v1::Header::new(v1::SenderKind::Robot, 1, 1, 1.0)),
        robot: 1,
        state: v1::RobotState::Idle as i32,
        mode: v1::DecisionMode::Coordinated as i32,
        pose: Some(v1::Pose2D::default()),
        rejected: counter.to_wire(),
        ..Default::default()
    };
    if let Err(e) = encode_checked(&status) {
        panic!("a status reporting {name} does not validate: {e}");
    }
}

/// Plain decoding of `bytes` as `M`, checked against `decode_any` and `probe`; an accepted
/// message re-encodes to bytes that decode to the same message, and a publisher may send it.
pub fn check_plain<M: WireMessage + Debug>(bytes: &[u8]) -> Option<M> {
    let got = decode::<M>(bytes);
    let any = decode_any(M::KIND, bytes);
    let head = probe(M::KIND, bytes);
    match got {
        Ok(msg) => {
            let msg = msg.into_inner();
            assert!(msg.validate().is_ok());
            assert!(head.is_ok(), "decoded but the probe fails: {head:?}");
            let any = any.expect("decode_any accepts what decode accepts");
            assert_eq!(any.kind(), M::KIND);
            let enc = encode(&msg);
            assert_eq!(any.encode(), enc, "decode_any decodes a different message");
            // A receiver relays what it accepted (pull replies): the relay must be accepted too.
            let checked = encode_checked(&msg)
                .unwrap_or_else(|e| panic!("accepted {} does not re-encode: {e}", M::KIND));
            assert_eq!(checked, enc);
            let again = decode::<M>(&enc)
                .unwrap_or_else(|e| panic!("re-encoded {} is rejected: {e}", M::KIND));
            assert_eq!(encode(&*again), enc, "decoding is not idempotent");
            Some(msg)
        }
        Err(e) => {
            check_error(&e);
            let any_err = any.expect_err("decode_any accepts what decode rejects");
            assert_eq!(any_err.reason(), e.reason());
            // `decode` probes first: a failing probe is decode's answer.
            if let Err(pe) = head {
                assert_eq!(pe, e);
            }
            None
        }
    }
}

/// [`decode_at`] of `bytes` on `key` as `M`, checked against `keys::parse` and [`decode`]: the
/// answer is the first failing step of key, kind, payload and subject, in that order.
pub fn check_at<M: WireMessage + Debug>(key: &str, bytes: &[u8]) {
    let got = decode_at::<M>(key, bytes);
    let parsed = keys::parse(key);
    let plain = || decode::<M>(bytes);
    match got {
        Ok(msg) => {
            let k = parsed.expect("decode_at accepted a key that does not parse");
            // Only canonical keys parse (access control relies on it).
            assert_eq!(k.to_key_expr(), key, "non-canonical key accepted");
            assert!(k.payloads().contains(&M::KIND));
            if let Key::Robot { robot, topic, .. } = &k
                && topic.binds_subject()
            {
                assert_eq!(msg.subject(), Some(*robot), "spoofed message accepted");
            }
            let p = plain().expect("decode_at accepted what decode rejects");
            assert_eq!(encode(&*p), encode(&*msg));
        }
        Err(e) => {
            check_error(&e);
            match parsed {
                Err(_) => assert_eq!(e.reason(), RejectReason::BadKey),
                Ok(k) if !k.payloads().contains(&M::KIND) => {
                    assert_eq!(e.reason(), RejectReason::WrongKey)
                }
                Ok(k) => match plain() {
                    Err(pe) => assert_eq!(pe, e),
                    Ok(m) => {
                        assert_eq!(e.reason(), RejectReason::Spoofed, "{e}");
                        let Key::Robot { robot, topic, .. } = k else {
                            panic!("spoofed on a key without a robot: {key}");
                        };
                        assert!(topic.binds_subject());
                        assert_ne!(m.subject(), Some(robot));
                    }
                },
            }
        }
    }
}

/// Extra rules of a validated tile: its cells decode to `tile_size²` values in every form.
pub fn check_valid_tile(t: &v1::TileDelta) {
    let n = t.cell_count();
    let wide = t
        .cells_i16()
        .unwrap_or_else(|e| panic!("validated tile's cells do not decode: {e}"));
    assert_eq!(wide.len(), n);
    let enc = CellEncoding::try_from(t.encoding).expect("validated encoding");
    match t.cells_i8() {
        Ok(narrow) => {
            assert!(matches!(enc, CellEncoding::I8 | CellEncoding::I8Rle));
            assert!(
                narrow
                    .iter()
                    .map(|&q| i16::from(q))
                    .eq(wide.iter().copied())
            );
        }
        Err(e) => {
            assert!(
                matches!(enc, CellEncoding::I16 | CellEncoding::I16Rle),
                "{e}"
            );
        }
    }
    // Re-encoding the cells compactly gives the same cells and a tile that still validates.
    let mut t2 = t.clone();
    t2.set_cells_i16(&wide);
    assert!(t2.cells.len() <= 2 * n);
    assert_eq!(t2.cells_i16().as_deref(), Ok(&wide[..]));
    if let Err(e) = t2.validate() {
        panic!("re-encoded cells do not validate: {e}");
    }
}

/// Extra rules of a validated scan: every beam classifies as something a receiver can use.
pub fn check_valid_scan(s: &v1::LaserScan) {
    for i in 0..s.ranges.len() {
        let b = s.beam(i).expect("beam in range");
        assert_ne!(b, Beam::OutOfRange);
        assert!(s.beam_angle(i).is_finite());
    }
    assert!(s.beam(s.ranges.len()).is_none());
}

/// The helpers a receiver may call on a message that was *not* validated must not panic.
pub fn check_unvalidated(bytes: &[u8]) {
    if let Ok(t) = v1::TileDelta::decode(bytes) {
        let _ = t.cell_count();
        let _ = t.cells_i8();
        let _ = t.cells_i16();
    }
    if let Ok(s) = v1::LaserScan::decode(bytes) {
        for i in 0..s.ranges.len().min(64) {
            let _ = s.beam(i);
            let _ = s.beam_angle(i);
        }
    }
    if let Some(kind) = std::str::from_utf8(bytes)
        .ok()
        .and_then(MessageKind::from_content_type)
    {
        assert!(
            kind.content_type() == std::str::from_utf8(bytes).unwrap()
                || kind.full_name() == std::str::from_utf8(bytes).unwrap()
                || format!("cairn.v1.{}", kind.name()) == std::str::from_utf8(bytes).unwrap()
        );
    }
}
