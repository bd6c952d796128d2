//! Moving AI `.map` files (Sturtevant, "Benchmarks for Grid-Based Pathfinding", 2012).
//!
//! ```text
//! type octile
//! height H
//! width W
//! map
//! <H rows of W characters, the first row at the top>
//! ```
//! `.` `G` `S` are passable (free), `@` `O` `T` `W` impassable (occupied); there is no unknown.

use std::path::Path;

use super::{MapError, check_size, geometry};
use crate::grid::{Cell, Grid};

fn terrain(c: char) -> Option<Cell> {
    match c {
        '.' | 'G' | 'S' => Some(Cell::Free),
        '@' | 'O' | 'T' | 'W' => Some(Cell::Occupied),
        _ => None,
    }
}

/// Parses a `.map` file with cells of `resolution` metres, origin at `(0, 0)`.
pub(crate) fn parse(bytes: &[u8], path: &Path, resolution: f64) -> Result<Grid<Cell>, MapError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        MapError::format(
            path,
            format!("not UTF-8 text (bad byte at offset {})", e.valid_up_to()),
        )
    })?;
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let mut height = None;
    let mut width = None;
    let mut kind = None;
    loop {
        let Some((n, line)) = lines.next() else {
            return Err(MapError::format(
                path,
                "file ends before the `map` line that starts the grid",
            ));
        };
        let mut words = line.split_whitespace();
        let (Some(key), value, None) = (words.next(), words.next(), words.next()) else {
            if line.trim().is_empty() {
                continue;
            }
            return Err(MapError::format(
                path,
                format!("line {n}: expected `KEY VALUE` in the header, found {line:?}"),
            ));
        };
        match (key, value) {
            ("map", None) => break,
            ("type", Some(v)) => kind = Some(v.to_owned()),
            ("height", Some(v)) => height = Some(header_number(path, n, "height", v)?),
            ("width", Some(v)) => width = Some(header_number(path, n, "width", v)?),
            _ => {
                return Err(MapError::format(
                    path,
                    format!("line {n}: unexpected header line {line:?}"),
                ));
            }
        }
    }
    match kind.as_deref() {
        Some("octile") => {}
        Some(other) => {
            return Err(MapError::format(
                path,
                format!("map type `{other}` is not supported (only `type octile`)"),
            ));
        }
        None => return Err(MapError::format(path, "header has no `type` line")),
    }
    let height = height.ok_or_else(|| MapError::format(path, "header has no `height` line"))?;
    let width = width.ok_or_else(|| MapError::format(path, "header has no `width` line"))?;
    check_size(path, width, height)?;
    let w = usize::try_from(width).expect("check_size caps width");
    let h = usize::try_from(height).expect("check_size caps height");

    let mut rows: Vec<Vec<Cell>> = Vec::with_capacity(h);
    for (n, line) in lines.by_ref() {
        if rows.len() == h {
            if line.trim().is_empty() {
                continue;
            }
            return Err(MapError::format(
                path,
                format!("line {n}: more than the {h} rows the header declares"),
            ));
        }
        let mut row = Vec::with_capacity(w);
        for (col, c) in line.chars().enumerate() {
            let cell = terrain(c).ok_or_else(|| MapError::BadTerrain {
                path: path.to_path_buf(),
                line: n,
                column: col + 1,
                found: c,
            })?;
            if row.len() == w {
                return Err(MapError::format(
                    path,
                    format!("line {n}: row longer than the declared width {w}"),
                ));
            }
            row.push(cell);
        }
        if row.len() != w {
            return Err(MapError::format(
                path,
                format!(
                    "line {n}: row has {} cells, the header says width {w}",
                    row.len()
                ),
            ));
        }
        rows.push(row);
    }
    if rows.len() != h {
        return Err(MapError::format(
            path,
            format!("truncated: {} of the {h} declared rows", rows.len()),
        ));
    }
    // The first text row is the top of the map; grid row 0 is the bottom.
    let cells: Vec<Cell> = rows.into_iter().rev().flatten().collect();
    let geometry = geometry(width, height, resolution, [0.0, 0.0]);
    Ok(Grid::from_vec(geometry, cells).expect("h rows of w cells each"))
}

fn header_number(path: &Path, line: usize, key: &str, value: &str) -> Result<u64, MapError> {
    value.parse::<u64>().map_err(|_| {
        MapError::format(
            path,
            format!("line {line}: `{key}` must be a non-negative integer, found {value:?}"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> &'static Path {
        Path::new("t.map")
    }

    fn parse_str(s: &str) -> Result<Grid<Cell>, MapError> {
        parse(s.as_bytes(), p(), 0.5)
    }

    #[test]
    fn parses_terrain_and_flips_rows() {
        let g = parse_str("type octile\r\nheight 2\r\nwidth 4\r\nmap\r\n.GS@\r\nOTW.\r\n").unwrap();
        assert_eq!((g.width(), g.height(), g.resolution()), (4, 2, 0.5));
        use crate::grid::Cell::{Free as F, Occupied as O};
        // Bottom row (the file's last) first.
        assert_eq!(g.data(), &[O, O, O, F, F, F, F, O]);
        assert_eq!(g.get(3, 1), Some(&O));
    }

    #[test]
    fn header_order_and_blank_trailing_lines() {
        let g = parse_str("type octile\nwidth 1\nheight 1\nmap\n.\n\n\n").unwrap();
        assert_eq!(g.data(), &[Cell::Free]);
    }

    fn err(s: &str) -> MapError {
        let e = parse_str(s).unwrap_err();
        assert!(e.to_string().starts_with("t.map: "), "{e}");
        e
    }

    #[test]
    fn bad_terrain_names_line_and_column() {
        let e = err("type octile\nheight 2\nwidth 3\nmap\n...\n.x.\n");
        assert!(
            matches!(
                e,
                MapError::BadTerrain {
                    line: 6,
                    column: 2,
                    found: 'x',
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("line 6, column 2"));
    }

    #[test]
    fn malformed_files() {
        let msg = |s: &str| err(s).to_string();
        assert!(msg("").contains("ends before the `map` line"));
        assert!(msg("type octile\nheight 1\nwidth 1\n").contains("ends before the `map`"));
        assert!(msg("type octile\nheight one\nwidth 1\nmap\n.\n").contains("line 2: `height`"));
        assert!(msg("type octile\nheight -1\nwidth 1\nmap\n.\n").contains("non-negative"));
        assert!(msg("type octile\nwidth 1\nmap\n.\n").contains("no `height`"));
        assert!(msg("height 1\nwidth 1\nmap\n.\n").contains("no `type`"));
        assert!(msg("type hex\nheight 1\nwidth 1\nmap\n.\n").contains("`hex` is not supported"));
        assert!(msg("type octile\ncolour red\nmap\n").contains("line 2: unexpected header"));
        assert!(msg("type octile\nheight 1 2\nmap\n").contains("line 2: expected `KEY VALUE`"));
        assert!(msg("type octile\nheight 2\nwidth 2\nmap\n..\n").contains("1 of the 2"));
        assert!(msg("type octile\nheight 1\nwidth 2\nmap\n.\n").contains("row has 1 cells"));
        assert!(msg("type octile\nheight 1\nwidth 2\nmap\n...\n").contains("row longer"));
        assert!(msg("type octile\nheight 1\nwidth 1\nmap\n.\n.\n").contains("line 6: more than"));
        assert!(msg("type octile\nheight 0\nwidth 1\nmap\n").contains("no cells"));
        assert!(msg("type octile\nheight 100000\nwidth 1\nmap\n").contains("too large"));
        assert!(
            err("type octile\nheight 1\nwidth 1\nmap\n\u{e9}\n")
                .to_string()
                .contains("'é'")
        );
        let e = parse(b"type octile\nheight 1\nwidth 1\nmap\n\xff\n", p(), 0.5).unwrap_err();
        assert!(e.to_string().contains("not UTF-8"), "{e}");
    }
}
