//! Netpbm gray maps: P5 (binary) and P2 (ASCII), any maxval up to 65535.

use std::path::Path;

use super::raster::{Raster, Samples};
use super::{MapError, check_size};
use crate::grid::{Cell, Grid};

/// PGM value written for each cell: map_saver's convention, which map_server's default
/// thresholds read back as the same cell.
pub(crate) fn pixel_of(cell: Cell) -> u8 {
    match cell {
        Cell::Occupied => 0,
        Cell::Free => 254,
        Cell::Unknown => 205,
    }
}

/// Image rows, top first, of a grid (whose row 0 is the bottom).
pub(crate) fn pixels_top_first(grid: &Grid<Cell>) -> Vec<u8> {
    let width = grid.width() as usize;
    let mut out = Vec::with_capacity(grid.data().len());
    for row in grid.data().chunks_exact(width.max(1)).rev() {
        out.extend(row.iter().map(|&c| pixel_of(c)));
    }
    out
}

/// Encodes a grid as a binary (P5) PGM.
pub(crate) fn encode(grid: &Grid<Cell>) -> Vec<u8> {
    let header = format!(
        "P5\n# CREATOR: cairn {:.6} m/pix\n{} {}\n255\n",
        grid.resolution(),
        grid.width(),
        grid.height()
    );
    let mut out = header.into_bytes();
    out.extend(pixels_top_first(grid));
    out
}

/// Decodes a P2 or P5 PGM.
pub(crate) fn decode(bytes: &[u8], path: &Path) -> Result<Raster, MapError> {
    let binary = match bytes.get(..2) {
        Some(b"P5") => true,
        Some(b"P2") => false,
        Some(b"P1" | b"P3" | b"P4" | b"P6") => {
            return Err(MapError::format(
                path,
                format!(
                    "netpbm type {} is not a gray map; only PGM (P2, P5) is read",
                    String::from_utf8_lossy(&bytes[..2])
                ),
            ));
        }
        _ => return Err(MapError::format(path, "not a PGM (no P2/P5 magic number)")),
    };
    let mut cursor = Cursor {
        bytes,
        pos: 2,
        path,
    };
    let width = cursor.header_number("width")?;
    let height = cursor.header_number("height")?;
    let maxval = cursor.header_number("maxval")?;
    if maxval == 0 || maxval > 65535 {
        return Err(MapError::format(
            path,
            format!("maxval {maxval} is outside 1..=65535"),
        ));
    }
    check_size(path, width, height)?;
    let maxval = u32::try_from(maxval).expect("checked <= 65535");
    let cells = usize::try_from(width * height).expect("check_size caps cells at 2^28");
    let samples = if binary {
        // Exactly one whitespace byte separates maxval from the raster.
        match bytes.get(cursor.pos) {
            Some(b) if b.is_ascii_whitespace() => cursor.pos += 1,
            _ => {
                return Err(MapError::format(
                    path,
                    "bad PGM header: no whitespace after maxval",
                ));
            }
        }
        let data = &bytes[cursor.pos..];
        let wide = maxval > 255;
        let need = cells * if wide { 2 } else { 1 };
        if data.len() < need {
            return Err(MapError::format(
                path,
                format!(
                    "truncated: {width}×{height} pixels need {need} bytes of data, found {}",
                    data.len()
                ),
            ));
        }
        let data = &data[..need];
        let samples = if wide {
            Samples::U16(
                data.chunks_exact(2)
                    .map(|b| u16::from_be_bytes([b[0], b[1]]))
                    .collect(),
            )
        } else {
            Samples::U8(data.to_vec())
        };
        check_maxval(&samples, maxval, width, path)?;
        samples
    } else {
        // Every ASCII sample takes a digit and a separator, so a file this short cannot hold
        // the raster: refuse before allocating for it.
        if (bytes.len() - cursor.pos) / 2 < cells.saturating_sub(1) {
            return Err(MapError::format(
                path,
                format!("truncated: too short for {width}×{height} ASCII pixels"),
            ));
        }
        let mut values = Vec::with_capacity(cells);
        for i in 0..cells {
            let v = cursor.raster_number().map_err(|e| match e {
                RasterError::End => MapError::format(
                    path,
                    format!("truncated: found {i} of {cells} ASCII pixel values"),
                ),
                RasterError::Bad(found) => MapError::format(
                    path,
                    format!("pixel {i}: expected a number, found {found:?}"),
                ),
            })?;
            if v > u64::from(maxval) {
                return Err(above_maxval(path, v, i, width, maxval));
            }
            values.push(u16::try_from(v).expect("v <= maxval <= 65535"));
        }
        Samples::U16(values)
    };
    Ok(Raster {
        width: u32::try_from(width).expect("check_size caps width"),
        height: u32::try_from(height).expect("check_size caps height"),
        maxval,
        colors: 1,
        stride: 1,
        samples,
    })
}

/// A sample above maxval has no defined occupancy; say where it is.
fn check_maxval(samples: &Samples, maxval: u32, width: u64, path: &Path) -> Result<(), MapError> {
    let found = match samples {
        // Bytes cannot exceed 255, so only a smaller maxval needs the scan.
        Samples::U8(s) if maxval < 255 => s
            .iter()
            .position(|&v| u32::from(v) > maxval)
            .map(|i| (i, u64::from(s[i]))),
        Samples::U8(_) => None,
        Samples::U16(s) => s
            .iter()
            .position(|&v| u32::from(v) > maxval)
            .map(|i| (i, u64::from(s[i]))),
    };
    match found {
        None => Ok(()),
        Some((i, v)) => Err(above_maxval(path, v, i, width, maxval)),
    }
}

fn above_maxval(path: &Path, value: u64, index: usize, width: u64, maxval: u32) -> MapError {
    let width = usize::try_from(width).unwrap_or(usize::MAX).max(1);
    MapError::format(
        path,
        format!(
            "pixel value {value} at image row {}, column {} exceeds maxval {maxval}",
            index / width,
            index % width
        ),
    )
}

enum RasterError {
    End,
    Bad(String),
}

struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl Cursor<'_> {
    /// Skips whitespace and `#` comments (which run to the end of the line).
    fn skip_blank(&mut self) {
        while let Some(&b) = self.bytes.get(self.pos) {
            if b == b'#' {
                while let Some(&c) = self.bytes.get(self.pos) {
                    if c == b'\n' || c == b'\r' {
                        break;
                    }
                    self.pos += 1;
                }
            } else if b.is_ascii_whitespace() {
                self.pos += 1;
            } else {
                break;
            }
        }
    }

    /// Reads a run of digits, saturating far past any accepted size.
    fn digits(&mut self) -> Option<u64> {
        let start = self.pos;
        let mut value: u64 = 0;
        while let Some(&b) = self.bytes.get(self.pos) {
            if !b.is_ascii_digit() {
                break;
            }
            value = value.saturating_mul(10).saturating_add(u64::from(b - b'0'));
            self.pos += 1;
        }
        (self.pos > start).then_some(value)
    }

    fn header_number(&mut self, name: &str) -> Result<u64, MapError> {
        self.skip_blank();
        let at = self.pos;
        match self.digits() {
            Some(v) => {
                // A number glued to other text ("384x384") is not a header field.
                match self.bytes.get(self.pos) {
                    Some(b) if !b.is_ascii_whitespace() && *b != b'#' => {
                        Err(self.bad_header(name, at))
                    }
                    _ => Ok(v),
                }
            }
            None => Err(self.bad_header(name, at)),
        }
    }

    fn bad_header(&self, name: &str, at: usize) -> MapError {
        if at >= self.bytes.len() {
            return MapError::format(
                self.path,
                format!("bad PGM header: file ends before the {name}"),
            );
        }
        let end = (at + 12).min(self.bytes.len());
        MapError::format(
            self.path,
            format!(
                "bad PGM header: expected the {name} (a non-negative integer), found {:?}",
                String::from_utf8_lossy(&self.bytes[at..end])
            ),
        )
    }

    fn raster_number(&mut self) -> Result<u64, RasterError> {
        self.skip_blank();
        let at = self.pos;
        if at >= self.bytes.len() {
            return Err(RasterError::End);
        }
        match self.digits() {
            Some(v) => Ok(v),
            None => {
                let end = (at + 12).min(self.bytes.len());
                Err(RasterError::Bad(
                    String::from_utf8_lossy(&self.bytes[at..end]).into_owned(),
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> &'static Path {
        Path::new("test.pgm")
    }

    fn u16s(r: &Raster) -> Vec<u16> {
        match &r.samples {
            Samples::U8(s) => s.iter().map(|&v| u16::from(v)).collect(),
            Samples::U16(s) => s.clone(),
        }
    }

    fn err(bytes: &[u8]) -> String {
        match decode(bytes, path()) {
            Ok(_) => panic!("decoded {:?}", String::from_utf8_lossy(bytes)),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.starts_with("test.pgm: "), "{msg}");
                msg
            }
        }
    }

    #[test]
    fn p5_8bit_with_comments() {
        let mut bytes = b"P5\n# a comment\n3 # inline\n2\n255\n".to_vec();
        bytes.extend([0, 1, 2, 3, 4, 255]);
        let r = decode(&bytes, path()).unwrap();
        assert_eq!((r.width, r.height, r.maxval), (3, 2, 255));
        assert_eq!(u16s(&r), vec![0, 1, 2, 3, 4, 255]);
    }

    #[test]
    fn p5_16bit_is_big_endian() {
        let mut bytes = b"P5 2 1 65535\n".to_vec();
        bytes.extend([0x01, 0x02, 0xff, 0xff]);
        let r = decode(&bytes, path()).unwrap();
        assert_eq!(r.maxval, 65535);
        assert_eq!(u16s(&r), vec![0x0102, 0xffff]);
    }

    #[test]
    fn p2_ascii() {
        let r = decode(b"P2\n# x\n2 2\n15\n0 15\n 7\n\n3\n", path()).unwrap();
        assert_eq!((r.width, r.height, r.maxval), (2, 2, 15));
        assert_eq!(u16s(&r), vec![0, 15, 7, 3]);
    }

    #[test]
    fn encode_decodes_back() {
        let geometry = crate::GridGeometry::new(2, 1, 0.05, [0.0, 0.0]);
        let grid = Grid::from_vec(geometry, vec![Cell::Free, Cell::Occupied]).unwrap();
        let r = decode(&encode(&grid), path()).unwrap();
        assert_eq!(u16s(&r), vec![254, 0]);
    }

    #[test]
    fn errors_name_the_fault() {
        assert!(err(b"").contains("no P2/P5"));
        assert!(err(b"GIF89a").contains("no P2/P5"));
        assert!(err(b"P6 1 1 255\n\0\0\0").contains("not a gray map"));
        assert!(err(b"P5\n").contains("ends before the width"));
        assert!(err(b"P5 3").contains("ends before the height"));
        assert!(err(b"P5 3 x 255\n").contains("expected the height"));
        assert!(err(b"P5 3x3 255\n").contains("expected the width"));
        assert!(err(b"P5 -3 3 255\n").contains("expected the width"));
        assert!(err(b"P5 2 2 0\n\0\0\0\0").contains("maxval 0"));
        assert!(err(b"P5 2 2 70000\n\0\0\0\0").contains("maxval 70000"));
        assert!(err(b"P5 2 2 255").contains("no whitespace after maxval"));
        assert!(err(b"P5 2 2 255\n\0\0\0").contains("need 4 bytes of data, found 3"));
        assert!(err(b"P5 2 2 65535\n\0\0\0\0").contains("need 8 bytes"));
        assert!(err(b"P5 0 2 255\n").contains("no cells"));
        assert!(err(b"P5 40000 2 255\n").contains("too large"));
        assert!(err(b"P5 20000 20000 255\n").contains("too large"));
        assert!(err(b"P5 99999999999999999999999 1 255\n").contains("too large"));
        assert!(err(b"P5 2 1 100\n\x00\x65").contains("value 101 at image row 0, column 1"));
        assert!(err(b"P2 2 2 255\n1 2 3").contains("truncated"));
        assert!(err(b"P2 2 2 255\n1 2 3      ").contains("found 3 of 4"));
        assert!(err(b"P2 2 2 255\n1 2 x 4").contains("pixel 2: expected a number"));
        assert!(err(b"P2 2 1 255\n1 300").contains("value 300"));
    }
}
