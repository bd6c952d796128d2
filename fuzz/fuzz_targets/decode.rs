//! Plain decoding (`cairn_proto::decode`, `decode_any`, `probe`) of the input as every message
//! kind, plus the cell and beam helpers on validated and unvalidated messages.
#![no_main]

use cairn_fuzz::checks::{check_plain, check_unvalidated, check_valid_scan, check_valid_tile};
use cairn_proto::{MessageKind, v1};
use libfuzzer_sys::fuzz_target;

fn plain<M: cairn_proto::WireMessage + std::fmt::Debug>(data: &[u8]) {
    let _ = check_plain::<M>(data);
}

fuzz_target!(|data: &[u8]| {
    for kind in MessageKind::ALL {
        match kind {
            MessageKind::TileDelta => {
                if let Some(t) = check_plain::<v1::TileDelta>(data) {
                    check_valid_tile(&t);
                }
            }
            MessageKind::LaserScan => {
                if let Some(s) = check_plain::<v1::LaserScan>(data) {
                    check_valid_scan(&s);
                }
            }
            k => cairn_fuzz::with_kind!(k, plain(data)),
        }
    }
    check_unvalidated(data);
});
