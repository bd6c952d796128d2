//! CDR payloads as rmw_zenoh publishes them: a 4-byte encapsulation header, then the message in
//! XCDR1 ("plain CDR") with every primitive aligned to its size, counted from the first byte
//! after the header (Fast-CDR's rule, which rmw_zenoh uses through `rmw_zenoh_cpp::Cdr`).

use byteorder::{BigEndian, ByteOrder, LittleEndian};
use cdr_encoding::CdrDeserializer;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Error, Path, Problem};

/// The encapsulation header rmw_zenoh writes on little-endian hosts: CDR_LE (`00 01`) and two
/// option bytes of zero.
pub const ENCAPSULATION_CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Bounds applied on every decode, before and after parsing. A config table for the processes
/// that speak ROS 2 (`[ros2.limits]`); unknown keys are refused.
#[derive(Debug, Clone, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Largest payload accepted, in bytes, header included (checked before parsing; it also
    /// bounds every allocation a decode makes). Default 32 MiB: a 4000 × 4000 cell map is 16 MB.
    pub max_payload_bytes: usize,
    /// Most elements in any one sequence field (ranges, points, cells, transforms, markers, …).
    /// Default 16 777 216.
    pub max_elements: usize,
    /// Longest string field, in bytes. Default 4096.
    pub max_string_bytes: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_payload_bytes: 32 * 1024 * 1024,
            max_elements: 16 * 1024 * 1024,
            max_string_bytes: 4096,
        }
    }
}

impl Limits {
    /// Refuses limits that would reject every message or cannot be honoured.
    pub fn validate(&self) -> Result<(), Error> {
        let root = Path::root("limits");
        if self.max_payload_bytes < ENCAPSULATION_CDR_LE.len() {
            return Err(root
                .field("max_payload_bytes")
                .invalid(Problem::OutOfRange("must be at least 4".into())));
        }
        if self.max_payload_bytes > u32::MAX as usize {
            return Err(root
                .field("max_payload_bytes")
                .invalid(Problem::OutOfRange("must fit in 32 bits".into())));
        }
        if self.max_elements == 0 {
            return Err(root
                .field("max_elements")
                .invalid(Problem::OutOfRange("must be at least 1".into())));
        }
        if self.max_string_bytes == 0 {
            return Err(root
                .field("max_string_bytes")
                .invalid(Problem::OutOfRange("must be at least 1".into())));
        }
        Ok(())
    }
}

/// A ROS 2 message type: its names, its RIHS01 type hash and its validation rules.
pub trait Message: Serialize + DeserializeOwned {
    /// The ROS type name, e.g. `sensor_msgs/msg/LaserScan`.
    const TYPE_NAME: &'static str;
    /// The DDS type name rmw_zenoh puts in keys, e.g. `sensor_msgs::msg::dds_::LaserScan_`.
    const DDS_TYPE_NAME: &'static str;
    /// The REP 2016 type hash, `RIHS01_` and 64 hex digits, identical in Jazzy and Kilted.
    const TYPE_HASH: &'static str;
    /// The short name used as the root of field paths in errors (`LaserScan`).
    const SHORT_NAME: &'static str;

    /// Checks every field rule below `path`.
    fn validate_at(&self, path: &Path<'_>, limits: &Limits) -> Result<(), Error>;

    /// Checks every field rule of this message.
    fn validate(&self, limits: &Limits) -> Result<(), Error> {
        self.validate_at(&Path::root(Self::SHORT_NAME), limits)
    }
}

/// Serializes `msg` into a payload as rmw_zenoh publishes it: [`ENCAPSULATION_CDR_LE`] and the
/// little-endian XCDR1 body, without trailing padding. Does not validate; see [`encode_checked`].
pub fn encode<M: Message>(msg: &M) -> Result<Vec<u8>, Error> {
    let mut out = Vec::with_capacity(64);
    out.extend_from_slice(&ENCAPSULATION_CDR_LE);
    cdr_encoding::to_writer::<M, LittleEndian, _>(&mut out, msg)
        .map_err(|e| Error::Encode(e.to_string()))?;
    Ok(out)
}

/// [`encode`], after refusing a message that [`decode`] with the same limits would refuse.
pub fn encode_checked<M: Message>(msg: &M, limits: &Limits) -> Result<Vec<u8>, Error> {
    msg.validate(limits)?;
    let out = encode(msg)?;
    if out.len() > limits.max_payload_bytes {
        return Err(Error::Oversized {
            len: out.len(),
            max: limits.max_payload_bytes,
        });
    }
    Ok(out)
}

/// Parses and validates a payload: size limit first, then the encapsulation header (CDR_LE or
/// CDR_BE; the option bytes are ignored, as Fast-CDR does), the body, at most 3 bytes of zero
/// padding after it, and the message's field rules.
pub fn decode<M: Message>(payload: &[u8], limits: &Limits) -> Result<M, Error> {
    if payload.len() > limits.max_payload_bytes {
        return Err(Error::Oversized {
            len: payload.len(),
            max: limits.max_payload_bytes,
        });
    }
    let Some((header, body)) = payload.split_first_chunk::<4>() else {
        return Err(Error::NoEncapsulation { len: payload.len() });
    };
    let (msg, used) = match [header[0], header[1]] {
        [0x00, 0x01] => parse::<M, LittleEndian>(body)?,
        [0x00, 0x00] => parse::<M, BigEndian>(body)?,
        other => return Err(Error::Encapsulation(other)),
    };
    let rest = body.get(used..).unwrap_or_default();
    if rest.len() > 3 || rest.iter().any(|&b| b != 0) {
        return Err(Error::TrailingBytes { count: rest.len() });
    }
    msg.validate(limits)?;
    Ok(msg)
}

fn parse<M: Message, BO: ByteOrder>(body: &[u8]) -> Result<(M, usize), Error> {
    let mut de = CdrDeserializer::<BO>::new(body);
    let msg = M::deserialize(&mut de).map_err(|e| Error::Malformed(e.to_string()))?;
    Ok((msg, de.bytes_consumed()))
}

// Field rules shared by the message modules.

pub(crate) fn finite64(path: &Path<'_>, v: f64) -> Result<(), Error> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(path.invalid(Problem::NonFinite))
    }
}

pub(crate) fn finite32(path: &Path<'_>, v: f32) -> Result<(), Error> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(path.invalid(Problem::NonFinite))
    }
}

pub(crate) fn all_finite64(path: &Path<'_>, vs: &[f64]) -> Result<(), Error> {
    match vs.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(path.invalid(Problem::OutOfRange(format!("element {i} is not finite")))),
    }
}

pub(crate) fn all_finite32(path: &Path<'_>, vs: &[f32]) -> Result<(), Error> {
    match vs.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(path.invalid(Problem::OutOfRange(format!("element {i} is not finite")))),
    }
}

pub(crate) fn string(path: &Path<'_>, s: &str, limits: &Limits) -> Result<(), Error> {
    if s.len() > limits.max_string_bytes {
        return Err(path.invalid(Problem::TooLong {
            len: s.len(),
            max: limits.max_string_bytes,
        }));
    }
    if s.contains('\0') {
        return Err(path.invalid(Problem::Nul));
    }
    Ok(())
}

pub(crate) fn elements(path: &Path<'_>, len: usize, limits: &Limits) -> Result<(), Error> {
    if len > limits.max_elements {
        Err(path.invalid(Problem::TooLong {
            len,
            max: limits.max_elements,
        }))
    } else {
        Ok(())
    }
}

/// Serde for fixed-size arrays longer than serde's 32, as CDR arrays: the elements only, no
/// length (covariances are `float64[36]`).
pub(crate) mod fixed_array {
    use std::fmt;
    use std::marker::PhantomData;

    use serde::de::{Deserialize, Deserializer, Error as _, SeqAccess, Visitor};
    use serde::ser::{Serialize, SerializeTuple, Serializer};

    pub fn serialize<S: Serializer, T: Serialize, const N: usize>(
        v: &[T; N],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for x in v {
            t.serialize_element(x)?;
        }
        t.end()
    }

    pub fn deserialize<'de, D, T, const N: usize>(d: D) -> Result<[T; N], D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de> + Default + Copy,
    {
        struct V<T, const N: usize>(PhantomData<T>);
        impl<'de, T: Deserialize<'de> + Default + Copy, const N: usize> Visitor<'de> for V<T, N> {
            type Value = [T; N];
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "an array of {N} elements")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[T; N], A::Error> {
                let mut out = [T::default(); N];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| A::Error::invalid_length(i, &self))?;
                }
                Ok(out)
            }
        }
        d.deserialize_tuple(N, V::<T, N>(PhantomData))
    }
}
