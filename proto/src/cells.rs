//! Tile cell encodings: int8 quantised log-odds or int16 fixed-point log-odds, each raw or
//! run-length encoded.
//!
//! A cell's log-odds `l` travels as `q = round(l / logodds_scale)` clamped to `[-127, 127]`
//! (−128 decodes but is never produced, so quantisation is symmetric); `q = 0` is unknown. Integers
//! are what makes merging deterministic: receivers sum layers' `q` (or `q·scale` computed once per
//! value), never floats accumulated in arrival order.

use crate::v1::CellEncoding;
use crate::{MessageKind, ProtoError};

/// Longest run of one RLE pair.
pub const MAX_RUN: usize = 255;

/// Quantises a log-odds value with `scale` log-odds per step; NaN counts as unknown (0).
pub fn quantize(logodds: f32, scale: f32) -> i8 {
    let q = (logodds / scale).round();
    if q.is_nan() {
        0
    } else {
        // `as` saturates; the clamp keeps -128 out so quantisation stays symmetric.
        (q.clamp(-127.0, 127.0)) as i8
    }
}

/// The log-odds a quantum stands for.
pub fn dequantize(q: i8, scale: f32) -> f32 {
    f32::from(q) * scale
}

/// Encodes cells (row-major, row 0 at the bottom) as `encoding` describes.
/// `CellEncoding::Unspecified` encodes as raw int8; receivers reject the enum value itself.
pub fn encode_cells(cells: &[i8], encoding: CellEncoding) -> Vec<u8> {
    match encoding {
        CellEncoding::I8Rle => encode_rle(cells),
        CellEncoding::I8 | CellEncoding::Unspecified | CellEncoding::I16 | CellEncoding::I16Rle => {
            cells.iter().map(|&q| q as u8).collect()
        }
    }
}

/// Picks the smaller of the raw and RLE int16 encodings (raw on a tie).
pub fn encode_cells_i16_compact(cells: &[i16]) -> (CellEncoding, Vec<u8>) {
    let mut rle = Vec::new();
    for (run, v) in runs(cells) {
        rle.push(run);
        rle.extend_from_slice(&v.to_le_bytes());
    }
    if rle.len() < 2 * cells.len() {
        (CellEncoding::I16Rle, rle)
    } else {
        let raw = cells.iter().flat_map(|v| v.to_le_bytes()).collect();
        (CellEncoding::I16, raw)
    }
}

/// The runs of equal cells, each at most [`MAX_RUN`] long: `(length, value)`.
fn runs<T: Copy + PartialEq>(cells: &[T]) -> impl Iterator<Item = (u8, T)> + '_ {
    let mut i = 0;
    std::iter::from_fn(move || {
        let v = *cells.get(i)?;
        let run = cells[i..]
            .iter()
            .take(MAX_RUN)
            .take_while(|&&c| c == v)
            .count();
        i += run;
        Some((run as u8, v))
    })
}

/// Expands `bytes` to `count` int16 cells, checking the layout first; int8 encodings widen.
pub fn decode_cells_i16(
    bytes: &[u8],
    encoding: CellEncoding,
    count: usize,
) -> Result<Vec<i16>, ProtoError> {
    if !matches!(encoding, CellEncoding::I16 | CellEncoding::I16Rle) {
        let narrow = decode_cells(bytes, encoding, count)?;
        return Ok(narrow.into_iter().map(i16::from).collect());
    }
    check_cells(bytes, encoding, count)?;
    Ok(match encoding {
        CellEncoding::I16 => bytes
            .chunks_exact(2)
            .map(|b| i16::from_le_bytes([b[0], b[1]]))
            .collect(),
        CellEncoding::I16Rle => {
            let mut cells = Vec::with_capacity(count);
            for t in bytes.chunks_exact(3) {
                let v = i16::from_le_bytes([t[1], t[2]]);
                cells.extend(std::iter::repeat_n(v, usize::from(t[0])));
            }
            cells
        }
        _ => unreachable!("int8 encodings are decoded above"),
    })
}

/// Picks the smaller of the raw and RLE encodings (raw on a tie).
pub fn encode_cells_compact(cells: &[i8]) -> (CellEncoding, Vec<u8>) {
    let rle = encode_rle(cells);
    if rle.len() < cells.len() {
        (CellEncoding::I8Rle, rle)
    } else {
        (CellEncoding::I8, encode_cells(cells, CellEncoding::I8))
    }
}

fn encode_rle(cells: &[i8]) -> Vec<u8> {
    runs(cells).flat_map(|(run, q)| [run, q as u8]).collect()
}

fn inconsistent(detail: &'static str) -> ProtoError {
    ProtoError::Inconsistent {
        kind: MessageKind::TileDelta,
        field: "cells",
        detail,
    }
}

/// Checks that `bytes` expand to exactly `count` cells under `encoding`, without allocating.
pub(crate) fn check_cells(
    bytes: &[u8],
    encoding: CellEncoding,
    count: usize,
) -> Result<(), ProtoError> {
    match encoding {
        CellEncoding::I8 => {
            if bytes.len() != count {
                return Err(inconsistent("raw int8 cells must be tile_size^2 bytes"));
            }
        }
        CellEncoding::I16 => {
            if bytes.len() != 2 * count {
                return Err(inconsistent(
                    "raw int16 cells must be 2 * tile_size^2 bytes",
                ));
            }
        }
        CellEncoding::I16Rle => {
            if !bytes.len().is_multiple_of(3) {
                return Err(inconsistent(
                    "int16 RLE cells must be (count, lo, hi) byte triples",
                ));
            }
            if bytes.len() > 2 * count {
                return Err(inconsistent(
                    "int16 RLE cells must not be longer than raw int16 cells",
                ));
            }
            check_runs(bytes.chunks_exact(3).map(|t| t[0]), count)?;
        }
        CellEncoding::I8Rle => {
            if !bytes.len().is_multiple_of(2) {
                return Err(inconsistent("RLE cells must be (count, value) byte pairs"));
            }
            check_runs(bytes.chunks_exact(2).map(|p| p[0]), count)?;
        }
        CellEncoding::Unspecified => {
            return Err(ProtoError::MissingField {
                kind: MessageKind::TileDelta,
                field: "encoding",
            });
        }
    }
    Ok(())
}

/// Checks RLE run lengths: none zero, summing to `count`.
fn check_runs(runs: impl Iterator<Item = u8>, count: usize) -> Result<(), ProtoError> {
    let mut total = 0usize;
    for run in runs {
        if run == 0 {
            return Err(inconsistent("RLE run of length 0"));
        }
        total += usize::from(run);
    }
    if total != count {
        return Err(inconsistent("RLE runs must expand to tile_size^2 cells"));
    }
    Ok(())
}

/// Expands `bytes` to `count` cells, checking the layout first. int16 encodings are not int8
/// cells: they are rejected as inconsistent here (use [`decode_cells_i16`]).
pub fn decode_cells(
    bytes: &[u8],
    encoding: CellEncoding,
    count: usize,
) -> Result<Vec<i8>, ProtoError> {
    check_cells(bytes, encoding, count)?;
    Ok(match encoding {
        CellEncoding::I8Rle => {
            let mut cells = Vec::with_capacity(count);
            for pair in bytes.chunks_exact(2) {
                cells.extend(std::iter::repeat_n(pair[1] as i8, usize::from(pair[0])));
            }
            cells
        }
        CellEncoding::I8 | CellEncoding::Unspecified => bytes.iter().map(|&b| b as i8).collect(),
        CellEncoding::I16 | CellEncoding::I16Rle => {
            return Err(inconsistent("int16 cells read as int8"));
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn quantization_is_symmetric_and_saturating() {
        assert_eq!(quantize(0.0, 0.1), 0);
        assert_eq!(quantize(f32::NAN, 0.1), 0);
        assert_eq!(quantize(1e9, 0.1), 127);
        assert_eq!(quantize(-1e9, 0.1), -127);
        assert_eq!(quantize(0.85, 0.1), 9);
        assert_eq!(quantize(-0.85, 0.1), -9);
        assert!((dequantize(9, 0.1) - 0.9).abs() < 1e-6);
    }

    #[test]
    fn rle_of_an_unknown_tile_is_tiny() {
        let cells = vec![0i8; 64 * 64];
        let (enc, bytes) = encode_cells_compact(&cells);
        assert_eq!(enc, CellEncoding::I8Rle);
        assert_eq!(bytes.len(), 2 * (4096usize).div_ceil(MAX_RUN));
        assert_eq!(decode_cells(&bytes, enc, 4096), Ok(cells));
    }

    #[test]
    fn bad_layouts_are_inconsistent() {
        let r = |b: &[u8], e, n| decode_cells(b, e, n).map_err(|e| e.reason());
        use crate::RejectReason::{Inconsistent, MissingField};
        assert_eq!(r(&[1, 2, 3], CellEncoding::I8, 4), Err(Inconsistent));
        assert_eq!(r(&[4, 0, 1], CellEncoding::I8Rle, 4), Err(Inconsistent));
        assert_eq!(r(&[0, 0, 4, 0], CellEncoding::I8Rle, 4), Err(Inconsistent));
        assert_eq!(r(&[3, 0], CellEncoding::I8Rle, 4), Err(Inconsistent));
        assert_eq!(r(&[3, 0, 2, 1], CellEncoding::I8Rle, 4), Err(Inconsistent));
        assert_eq!(r(&[0; 4], CellEncoding::Unspecified, 4), Err(MissingField));
    }

    #[test]
    fn int16_layouts_are_checked() {
        let r = |b: &[u8], e, n| decode_cells_i16(b, e, n).map_err(|e| e.reason());
        use crate::RejectReason::Inconsistent;
        assert_eq!(r(&[1, 2, 3], CellEncoding::I16, 2), Err(Inconsistent));
        assert_eq!(r(&[2, 0, 1, 0], CellEncoding::I16Rle, 2), Err(Inconsistent));
        assert_eq!(
            r(&[0, 0, 1, 2, 0, 1], CellEncoding::I16Rle, 2),
            Err(Inconsistent)
        );
        assert_eq!(
            r(&[2, 0xff, 0x7f], CellEncoding::I16Rle, 2),
            Ok(vec![i16::MAX; 2])
        );
        assert_eq!(r(&[2, 0xfe], CellEncoding::I8Rle, 2), Ok(vec![-2, -2]));
        assert_eq!(
            decode_cells(&[1, 0, 0], CellEncoding::I16Rle, 1).map_err(|e| e.reason()),
            Err(Inconsistent)
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn int16_encodings_round_trip(
            cells in prop::collection::vec(prop_oneof![Just(0i16), Just(-2040i16), any::<i16>()], 0..3000)
        ) {
            let (enc, bytes) = encode_cells_i16_compact(&cells);
            prop_assert!(bytes.len() <= 2 * cells.len());
            prop_assert_eq!(decode_cells_i16(&bytes, enc, cells.len()), Ok(cells));
        }

        #[test]
        fn both_encodings_round_trip(
            cells in prop::collection::vec(prop_oneof![Just(0i8), Just(-40i8), any::<i8>()], 0..2000)
        ) {
            for enc in [CellEncoding::I8, CellEncoding::I8Rle] {
                let bytes = encode_cells(&cells, enc);
                prop_assert_eq!(decode_cells(&bytes, enc, cells.len()), Ok(cells.clone()));
            }
            let (enc, bytes) = encode_cells_compact(&cells);
            prop_assert!(bytes.len() <= cells.len());
            prop_assert_eq!(decode_cells(&bytes, enc, cells.len()), Ok(cells));
        }
    }
}
