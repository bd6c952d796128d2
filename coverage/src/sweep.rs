//! The two baseline planners, each in a [`Frame`] whose lanes run along grid columns (the
//! boustrophedon planner is [`crate::cellsweep`]).
//!
//! - [`lawnmower`]: one lane every `step` columns over the whole region (and one on its last
//!   column), each column's runs swept in boustrophedon order, A* between runs.
//! - [`spanning_tree`]: spanning-tree coverage (Gabriely and Rimon, Annals of Mathematics and
//!   Artificial Intelligence 31, 2001) on blocks of 2 × 2 sub-cells of `step` cells.

use crate::CoverError;
use crate::bcd::column_segments;
use crate::region::Frame;
use crate::route::{CellPath, transit_to};

fn d2(a: (i64, i64), b: (i64, i64)) -> i64 {
    (a.0 - b.0).pow(2) + (a.1 - b.1).pow(2)
}

/// The plain lawnmower from `start` (frame cell, legal).
pub(crate) fn lawnmower(
    frame: &Frame,
    start: (i64, i64),
    step: i64,
) -> Result<CellPath, CoverError> {
    let columns: Vec<i64> = (0..frame.width)
        .filter(|&x| (0..frame.height).any(|y| frame.is_legal(x, y)))
        .collect();
    let mut path = CellPath::default();
    path.push(start, false);
    let (Some(&x0), Some(&x1)) = (columns.first(), columns.last()) else {
        return Ok(path);
    };
    let mut lanes: Vec<i64> = (x0..=x1).step_by(step as usize).collect();
    if lanes.last() != Some(&x1) {
        lanes.push(x1);
    }
    for (k, &x) in lanes.iter().enumerate() {
        let mut runs = column_segments(frame, x);
        let up = k % 2 == 0;
        if !up {
            runs.reverse();
        }
        for (lo, hi) in runs {
            let (a, b) = if up { (lo, hi) } else { (hi, lo) };
            transit_to(&frame.trav, &mut path, (x, a))?;
            path.push((x, b), true);
        }
    }
    path.trim_trailing_transit();
    path.merge_collinear();
    Ok(path)
}

/// Spanning-tree coverage from `start` (frame cell, legal). Blocks of `2·step` cells whose
/// four sub-cell centres and the square between them are legal are the tree's vertices;
/// neighbouring blocks are joined when the two lines between their sub-cell centres are legal
/// too. The path circumnavigates a breadth-first spanning tree from the block nearest the
/// start, visiting every sub-cell centre of the tree's blocks once. Blocks that are partly
/// blocked are not covered (the method's known limit).
pub(crate) fn spanning_tree(
    frame: &Frame,
    start: (i64, i64),
    step: i64,
) -> Result<CellPath, CoverError> {
    let s = step;
    let mut path = CellPath::default();
    path.push(start, false);
    let (mut xmin, mut ymin) = (i64::MAX, i64::MAX);
    for y in 0..frame.height {
        for x in 0..frame.width {
            if frame.is_legal(x, y) {
                xmin = xmin.min(x);
                ymin = ymin.min(y);
            }
        }
    }
    if xmin == i64::MAX {
        return Ok(path);
    }
    let mi = ((frame.width - xmin) / (2 * s)).max(0) + 1;
    let mj = ((frame.height - ymin) / (2 * s)).max(0) + 1;
    let corner = |i: i64, j: i64| (xmin + 2 * i * s, ymin + 2 * j * s);
    let rect_legal = |x0: i64, y0: i64, x1: i64, y1: i64| {
        (y0..=y1).all(|y| (x0..=x1).all(|x| frame.is_legal(x, y)))
    };
    let usable: Vec<bool> = (0..mi * mj)
        .map(|k| {
            let (px, py) = corner(k % mi, k / mi);
            rect_legal(px, py, px + s, py + s)
        })
        .collect();
    // Whether block (i, j) joins its +x (`di == 1`) or +y neighbour.
    let joined = |i: i64, j: i64, di: i64| {
        let (px, py) = corner(i, j);
        if di == 1 {
            rect_legal(px + s, py, px + 2 * s, py) && rect_legal(px + s, py + s, px + 2 * s, py + s)
        } else {
            rect_legal(px, py + s, px, py + 2 * s) && rect_legal(px + s, py + s, px + s, py + 2 * s)
        }
    };
    // Root: in the largest group of joined usable blocks (ties: the group first in row-major
    // order), the block whose centre is nearest the start; the tour reaches it by A*.
    let nbrs = |k: i64| {
        let (i, j) = (k % mi, k / mi);
        [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
            .into_iter()
            .filter_map(move |(di, dj)| {
                let (ni, nj) = (i + di, j + dj);
                (ni >= 0 && nj >= 0 && ni < mi && nj < mj).then_some((ni, nj, di, dj))
            })
    };
    let mut group = vec![usize::MAX; (mi * mj) as usize];
    let mut sizes: Vec<usize> = Vec::new();
    for k0 in 0..mi * mj {
        if !usable[k0 as usize] || group[k0 as usize] != usize::MAX {
            continue;
        }
        let g = sizes.len();
        sizes.push(0);
        group[k0 as usize] = g;
        let mut queue = std::collections::VecDeque::from([k0]);
        while let Some(k) = queue.pop_front() {
            sizes[g] += 1;
            let (i, j) = (k % mi, k / mi);
            for (ni, nj, di, dj) in nbrs(k) {
                let nk = nj * mi + ni;
                if !usable[nk as usize] || group[nk as usize] != usize::MAX {
                    continue;
                }
                let ok = if di + dj > 0 {
                    joined(i, j, di)
                } else {
                    joined(ni, nj, -di)
                };
                if ok {
                    group[nk as usize] = g;
                    queue.push_back(nk);
                }
            }
        }
    }
    let biggest = (0..sizes.len()).max_by_key(|&g| (sizes[g], std::cmp::Reverse(g)));
    let root = (0..mi * mj)
        .filter(|&k| biggest.is_some() && Some(group[k as usize]) == biggest)
        .min_by_key(|&k| {
            let (px, py) = corner(k % mi, k / mi);
            (d2((px + s / 2, py + s / 2), start), k)
        });
    let Some(root) = root else {
        return Ok(path);
    };
    // Breadth-first tree; `side[k]` bit 0..4: a tree edge leaves block k towards +x, -x, +y, -y.
    let mut side = vec![0u8; (mi * mj) as usize];
    let mut seen = vec![false; (mi * mj) as usize];
    seen[root as usize] = true;
    let mut queue = std::collections::VecDeque::from([root]);
    let mut blocks = 0usize;
    while let Some(k) = queue.pop_front() {
        blocks += 1;
        let (i, j) = (k % mi, k / mi);
        for (bit, di, dj) in [(0u8, 1i64, 0i64), (1, -1, 0), (2, 0, 1), (3, 0, -1)] {
            let (ni, nj) = (i + di, j + dj);
            if ni < 0 || nj < 0 || ni >= mi || nj >= mj {
                continue;
            }
            let nk = nj * mi + ni;
            if seen[nk as usize] || !usable[nk as usize] {
                continue;
            }
            let ok = if di + dj > 0 {
                joined(i, j, di)
            } else {
                joined(ni, nj, -di)
            };
            if !ok {
                continue;
            }
            seen[nk as usize] = true;
            side[k as usize] |= 1 << bit;
            side[nk as usize] |= 1 << (bit ^ 1);
            queue.push_back(nk);
        }
    }
    // Sub-cell graph: lattice (2·mi) × (2·mj); each tree block's 4-cycle, minus the sides a
    // tree edge crosses, plus the two links across each tree edge.
    let sw = 2 * mi;
    let sub = |a: i64, b: i64| (b * sw + a) as usize;
    let mut nbr: Vec<Vec<usize>> = vec![Vec::new(); (sw * 2 * mj) as usize];
    let link = |nbr: &mut Vec<Vec<usize>>, p: usize, q: usize| {
        nbr[p].push(q);
        nbr[q].push(p);
    };
    for k in 0..mi * mj {
        if !seen[k as usize] {
            continue;
        }
        let (i, j) = (k % mi, k / mi);
        let (a, b) = (2 * i, 2 * j);
        let sd = side[k as usize];
        let (bl, br, tl, tr) = (sub(a, b), sub(a + 1, b), sub(a, b + 1), sub(a + 1, b + 1));
        if sd & 1 == 0 {
            link(&mut nbr, br, tr);
        } else {
            // Across to the right neighbour's left sub-cells.
            link(&mut nbr, br, sub(a + 2, b));
            link(&mut nbr, tr, sub(a + 2, b + 1));
        }
        if sd & 2 == 0 {
            link(&mut nbr, bl, tl);
        }
        if sd & 4 == 0 {
            link(&mut nbr, tl, tr);
        } else {
            link(&mut nbr, tl, sub(a, b + 2));
            link(&mut nbr, tr, sub(a + 1, b + 2));
        }
        if sd & 8 == 0 {
            link(&mut nbr, bl, br);
        }
    }
    let pos = |q: usize| {
        let (a, b) = (q as i64 % sw, q as i64 / sw);
        (xmin + a * s, ymin + b * s)
    };
    let first = (0..nbr.len())
        .filter(|&q| !nbr[q].is_empty())
        .min_by_key(|&q| (d2(pos(q), start), q))
        .ok_or(CoverError::Internal("empty spanning tree"))?;
    transit_to(&frame.trav, &mut path, pos(first))?;
    let (mut prev, mut at) = (usize::MAX, first);
    for _ in 1..4 * blocks {
        let next = nbr[at]
            .iter()
            .copied()
            .find(|&q| q != prev)
            .ok_or(CoverError::Internal("spanning-tree cycle broken"))?;
        path.push(pos(next), true);
        prev = at;
        at = next;
    }
    path.merge_collinear();
    Ok(path)
}
