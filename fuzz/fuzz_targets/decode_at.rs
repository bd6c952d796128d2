//! `cairn_proto::decode_at` of every message kind on a key derived from the input (format:
//! `src/input.rs`), checked against `keys::parse` and plain `decode`.
#![no_main]

use cairn_fuzz::checks::check_at;
use cairn_fuzz::input::split_keyed;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some(k) = split_keyed(data) else {
        return;
    };
    cairn_fuzz::with_kind!(k.kind, check_at(&k.key, k.payload));
});
