//! The zenoh attachment of every rmw_zenoh publication, and entity GIDs.
//!
//! Layout (rmw_zenoh `attachment_helpers.cpp`, `AttachmentData::serialize_to_zbytes`, written
//! with zenoh-cpp's `zenoh::ext::Serializer`, which serializes integers little-endian and a
//! `std::array<uint8_t, 16>` as a sequence: a LEB128 length, then the elements):
//!
//! | offset | bytes | field |
//! |---:|---:|---|
//! | 0 | 8 | sequence number, `i64` LE, per publisher, the first is 1 |
//! | 8 | 8 | source timestamp, `i64` LE, ns since the UNIX epoch (system clock) |
//! | 16 | 1 | `0x10`, the GID's length (16) as LEB128 |
//! | 17 | 16 | the publisher's GID |

use xxhash_rust::xxh3::xxh3_128;

use crate::error::Error;

/// An entity's 16-byte global id, as rmw_zenoh derives it from the entity's liveliness token.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Gid(pub [u8; 16]);

impl Gid {
    /// The GID rmw_zenoh gives the entity whose liveliness token key expression is `token`
    /// (`liveliness::Entity`'s constructor): XXH3-128 (seed 0, default secret) of the key's
    /// bytes, stored as the low 64 bits then the high 64 bits, each in host byte order, which is
    /// little-endian on every platform rmw_zenoh ships for.
    pub fn from_token_key(token: &str) -> Self {
        let h = xxh3_128(token.as_bytes());
        let mut out = [0u8; 16];
        // Truncations are the point: the low and the high 64 bits.
        out[..8].copy_from_slice(&(h as u64).to_le_bytes());
        out[8..].copy_from_slice(&((h >> 64) as u64).to_le_bytes());
        Self(out)
    }

    /// Lowercase hex, 32 digits.
    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// What rmw_zenoh attaches to each publication.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Attachment {
    /// Per-publisher counter; rmw_zenoh starts at 1 and adds 1 per publication.
    pub sequence_number: i64,
    /// Publication time, ns since the UNIX epoch.
    pub source_timestamp: i64,
    /// The publisher's GID.
    pub source_gid: Gid,
}

impl Attachment {
    /// Encoded length in bytes.
    pub const LEN: usize = 33;

    /// The 33 bytes rmw_zenoh writes.
    pub fn encode(&self) -> [u8; Self::LEN] {
        let mut out = [0u8; Self::LEN];
        out[..8].copy_from_slice(&self.sequence_number.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_timestamp.to_le_bytes());
        out[16] = 16;
        out[17..].copy_from_slice(&self.source_gid.0);
        out
    }

    /// Parses the 33-byte layout. rmw_zenoh's own reader tolerates bytes after the GID; this
    /// one refuses them, and any GID length other than 16 (as rmw_zenoh does).
    pub fn decode(bytes: &[u8]) -> Result<Self, Error> {
        if bytes.len() != Self::LEN {
            return Err(Error::BadAttachment(if bytes.len() < Self::LEN {
                "shorter than 33 bytes"
            } else {
                "longer than 33 bytes"
            }));
        }
        let mut seq = [0u8; 8];
        seq.copy_from_slice(&bytes[..8]);
        let mut ts = [0u8; 8];
        ts.copy_from_slice(&bytes[8..16]);
        if bytes[16] != 16 {
            return Err(Error::BadAttachment("GID length is not 16"));
        }
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&bytes[17..]);
        Ok(Self {
            sequence_number: i64::from_le_bytes(seq),
            source_timestamp: i64::from_le_bytes(ts),
            source_gid: Gid(gid),
        })
    }
}

/// One publisher's attachments, numbered as rmw_zenoh numbers them (`PublisherData`: the
/// counter starts at 1 and goes up by one per publication).
#[derive(Debug, Clone)]
pub struct PublisherSequence {
    gid: Gid,
    next: i64,
}

impl PublisherSequence {
    /// The sequence of the publisher whose GID is `gid` ([`crate::keys::Token::gid`]).
    pub fn new(gid: Gid) -> Self {
        Self { gid, next: 1 }
    }

    /// The attachment of the next publication, stamped `source_timestamp` (ns since the UNIX
    /// epoch; the caller's clock).
    pub fn next_attachment(&mut self, source_timestamp: i64) -> Attachment {
        let a = Attachment {
            sequence_number: self.next,
            source_timestamp,
            source_gid: self.gid,
        };
        self.next = self.next.saturating_add(1);
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_by_hand() {
        let a = Attachment {
            sequence_number: 1,
            source_timestamp: 0x0102_0304_0506_0708,
            source_gid: Gid(core::array::from_fn(|i| i as u8 + 0xa0)),
        };
        let b = a.encode();
        assert_eq!(&b[..8], &[1, 0, 0, 0, 0, 0, 0, 0]);
        assert_eq!(&b[8..16], &[8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(b[16], 0x10);
        assert_eq!(b[17], 0xa0);
        assert_eq!(b[32], 0xaf);
        assert_eq!(Attachment::decode(&b), Ok(a));
    }

    #[test]
    fn other_layouts_are_refused() {
        let good = Attachment {
            sequence_number: -5,
            source_timestamp: i64::MAX,
            source_gid: Gid([7; 16]),
        }
        .encode();
        assert!(Attachment::decode(&good[..32]).is_err());
        let mut long = good.to_vec();
        long.push(0);
        assert!(Attachment::decode(&long).is_err());
        let mut len = good;
        len[16] = 15;
        assert_eq!(
            Attachment::decode(&len),
            Err(Error::BadAttachment("GID length is not 16"))
        );
        assert!(Attachment::decode(&[]).is_err());
    }

    #[test]
    fn sequence_numbers_start_at_one() {
        let mut seq = PublisherSequence::new(Gid([3; 16]));
        let a = seq.next_attachment(10);
        let b = seq.next_attachment(20);
        assert_eq!((a.sequence_number, b.sequence_number), (1, 2));
        assert_eq!((a.source_timestamp, b.source_gid), (10, Gid([3; 16])));
    }

    #[test]
    fn gid_halves_are_low_then_high() {
        let key = "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener";
        let h = xxh3_128(key.as_bytes());
        let gid = Gid::from_token_key(key);
        assert_eq!(u64::from_le_bytes(gid.0[..8].try_into().unwrap()), h as u64);
        assert_eq!(
            u64::from_le_bytes(gid.0[8..].try_into().unwrap()),
            (h >> 64) as u64
        );
        assert_eq!(gid.to_hex().len(), 32);
    }
}
