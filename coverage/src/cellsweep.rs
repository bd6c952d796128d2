//! The boustrophedon planner: cells of the decomposition (small islands merged in) in the order
//! of the Euler tour of their Reeb graph, each swept by lanes along its columns, consecutive
//! lanes joined along the cell's top or bottom boundary (so slopes between lanes are swept
//! too), transits by A*.
//!
//! Lanes lie on one lattice, every `step` columns, for the whole map, so neighbouring cells'
//! lanes continue each other's spacing instead of doubling up at every critical point. A cell
//! side mostly facing an obstacle gets a lane of its own; the parts of other sides facing an
//! obstacle get short *spurs*, so the strip the tool can reach beyond them is swept. What the
//! tool already swept (lanes, connectors and transits so far) is tracked, and a lane or spur
//! that would add less than [`WORTH`] of its length in new cells is left out.

use crate::CoverError;
use crate::bcd::{Decomposition, SweepCell, chains, decompose, join, merge_islands};
use crate::euler::{GraphEdge, Tour, euler_tour};
use crate::region::Frame;
use crate::route::{CellPath, simplify, transit_to};

/// A cell side facing obstacles over at least this fraction of its length gets its own lane.
pub const EDGE_FACING: f64 = 0.5;

/// A lane (or spur) is left out when it would sweep fewer new cells than this fraction of its
/// length in cells: a quarter-cell-wide sliver along it is not worth driving it for.
pub const WORTH: f64 = 0.25;

/// A spur is driven only when it would sweep at least this many new cells per cell of its
/// length: it costs a transit there besides its own length.
pub const SPUR_WORTH: f64 = 1.0;

/// Islands up to this many lane spacings wide are merged into the cells around them.
pub const ISLAND_LANES: i64 = 2;

/// A boustrophedon plan in its frame.
#[derive(Debug, Clone)]
pub(crate) struct BcdPlan {
    pub path: CellPath,
    pub decomposition: Decomposition,
    /// The chains of cells swept in one go.
    pub cells: Vec<SweepCell>,
    pub tour: Tour,
    /// Chains in the order they are swept.
    pub order: Vec<usize>,
}

/// Runs of the side column `x` whose neighbour column `x + dx` is not reachable: the parts of
/// that side facing an obstacle rather than another cell.
fn facing_runs(frame: &Frame, cell: &SweepCell, x: i64, dx: i64) -> Vec<(i64, i64)> {
    let mut out: Vec<(i64, i64)> = Vec::new();
    for &(lo, hi) in cell.col(x) {
        for y in lo..=hi {
            if frame.is_legal(x + dx, y) {
                continue;
            }
            match out.last_mut() {
                Some(r) if r.1 + 1 == y => r.1 = y,
                _ => out.push((y, y)),
            }
        }
    }
    out
}

fn len(col: &[(i64, i64)]) -> i64 {
    col.iter().map(|s| s.1 - s.0 + 1).sum()
}

/// Lane columns of a cell: the lattice columns in it, its sides where they mostly face an
/// obstacle, its middle column if nothing else; a lane whose neighbours are within `step` of
/// each other is dropped.
fn lane_columns(frame: &Frame, cell: &SweepCell, step: i64, phase: i64) -> Vec<i64> {
    let (x0, x1) = (cell.x0, cell.x1() - 1);
    let facing = |x: i64, dx: i64| {
        let n: i64 = facing_runs(frame, cell, x, dx)
            .iter()
            .map(|r| r.1 - r.0 + 1)
            .sum();
        n as f64 / len(cell.col(x)).max(1) as f64
    };
    let mut lanes: Vec<i64> = Vec::new();
    if facing(x0, -1) >= EDGE_FACING {
        lanes.push(x0);
    }
    let first = x0 + (phase - x0).rem_euclid(step);
    lanes.extend((first..=x1).step_by(step as usize));
    if facing(x1, 1) >= EDGE_FACING {
        lanes.push(x1);
    }
    lanes.dedup();
    if lanes.is_empty() {
        lanes.push((x0 + x1) / 2);
    }
    let mut k = 1;
    while k + 1 < lanes.len() {
        if lanes[k + 1] - lanes[k - 1] <= step {
            lanes.remove(k);
        } else {
            k += 1;
        }
    }
    lanes
}

/// Spurs on one side: `(column, run)` for the runs facing an obstacle, when the nearest lane is
/// two or more columns away (nearer, the unswept strip is a sliver). Runs of one cell are left.
fn spurs(frame: &Frame, cell: &SweepCell, lanes: &[i64], left: bool) -> Vec<(i64, (i64, i64))> {
    let (x0, x1) = (cell.x0, cell.x1() - 1);
    let (side, dx, nearest) = if left {
        (x0, -1, lanes.iter().copied().min())
    } else {
        (x1, 1, lanes.iter().copied().max())
    };
    match nearest {
        Some(n) if (n - side).abs() >= 2 => facing_runs(frame, cell, side, dx)
            .into_iter()
            .filter(|r| r.1 > r.0)
            .map(|r| (side, r))
            .collect(),
        _ => Vec::new(),
    }
}

/// The staircase along the cell's top (`top`) or bottom boundary from column `a` to column
/// `b`, from `(a, f(a))` to `(b, f(b))`, 4-connected inside the cell: consecutive columns'
/// top (bottom) segments overlap, so each step is a vertical move inside one column's segment
/// and a horizontal one into the next.
fn boundary_walk(cell: &SweepCell, a: i64, b: i64, top: bool) -> Vec<(i64, i64)> {
    let outer = |c: i64| {
        let col = cell.col(c);
        let s = if top { col.last() } else { col.first() };
        s.copied().unwrap_or((0, -1))
    };
    let f = |c: i64| if top { outer(c).1 } else { outer(c).0 };
    let dir = if b >= a { 1 } else { -1 };
    let mut out = vec![(a, f(a))];
    let mut c = a;
    while c != b {
        let n = c + dir;
        let (y, yn) = (f(c), f(n));
        let (lo, hi) = outer(c);
        if (lo..=hi).contains(&yn) {
            out.push((c, yn));
            out.push((n, yn));
        } else {
            out.push((n, y));
            out.push((n, yn));
        }
        c = n;
    }
    out.dedup();
    out
}

/// What the tool has swept so far in this frame, by the metrics' sample-point rule.
#[derive(Debug)]
struct Swept {
    w: i64,
    h: i64,
    /// Tool half-width, cells.
    r: f64,
    cells: Vec<bool>,
    /// Path vertices already rasterised.
    done: usize,
}

impl Swept {
    fn new(frame: &Frame, r: f64) -> Self {
        Self {
            w: frame.width,
            h: frame.height,
            r,
            cells: vec![false; (frame.width * frame.height) as usize],
            done: 0,
        }
    }

    fn update(&mut self, path: &CellPath) {
        for k in self.done.max(1)..path.cells.len() {
            let (a, b) = (path.cells[k - 1], path.cells[k]);
            let c = |p: (i64, i64)| [p.0 as f64 + 0.5, p.1 as f64 + 0.5];
            let (w, cells) = (self.w, &mut self.cells);
            crate::metrics::capsule(c(a), c(b), self.r, w, self.h, |x, y, _| {
                cells[(y * w + x) as usize] = true;
            });
        }
        self.done = path.cells.len();
    }

    /// Tool-reachable cells of column `x`, rows `lo..=hi`, not swept yet.
    fn missing(&self, frame: &Frame, x: i64, lo: i64, hi: i64) -> usize {
        if x < 0 || x >= self.w {
            return 0;
        }
        (lo.max(0)..=hi.min(self.h - 1))
            .filter(|&y| frame.is_tool(x, y) && !self.cells[(y * self.w + x) as usize])
            .count()
    }
}

fn d2(a: (i64, i64), b: (i64, i64)) -> i64 {
    (a.0 - b.0).pow(2) + (a.1 - b.1).pow(2)
}

/// Everything one cell contributes: spurs before, lanes, spurs after (in sweep order).
struct CellWork {
    before: Vec<(i64, (i64, i64))>,
    lanes: Vec<i64>,
    after: Vec<(i64, (i64, i64))>,
}

/// The lanes and spurs of `cell` still worth driving given what is swept.
fn cell_work(frame: &Frame, cell: &SweepCell, step: i64, phase: i64, swept: &Swept) -> CellWork {
    let all = lane_columns(frame, cell, step, phase);
    let (x0, x1) = (cell.x0, cell.x1() - 1);
    let reach = swept.r.floor() as i64;
    // Each lane answers for the columns nearer to it than to its neighbours (and, on the
    // cell's sides, the strip the tool reaches beyond them).
    let mut lanes = Vec::with_capacity(all.len());
    for (k, &c) in all.iter().enumerate() {
        let from = if k == 0 {
            x0 - reach
        } else {
            (all[k - 1] + c) / 2 + 1
        };
        let to = all.get(k + 1).map_or(x1 + reach, |&n| (c + n) / 2);
        let new: usize = (from..=to)
            .map(|x| {
                cell.col(x.clamp(x0, x1))
                    .iter()
                    .map(|&(lo, hi)| swept.missing(frame, x, lo, hi))
                    .sum::<usize>()
            })
            .sum();
        if new as f64 > WORTH * len(cell.col(c)) as f64 {
            lanes.push(c);
        }
    }
    let mut before = spurs(frame, cell, &all, true);
    let mut after = spurs(frame, cell, &all, false);
    before.retain(|&(x, r)| worth(frame, swept, &(x, r, -1)));
    after.retain(|&(x, r)| worth(frame, swept, &(x, r, 1)));
    CellWork {
        before,
        lanes,
        after,
    }
}

/// A spur: from the nearer end of the run to the other.
fn spur(
    frame: &Frame,
    path: &mut CellPath,
    (x, (lo, hi)): (i64, (i64, i64)),
) -> Result<(), CoverError> {
    let here = path.end().unwrap_or((x, lo));
    let (a, b) = if d2(here, (x, lo)) <= d2(here, (x, hi)) {
        (lo, hi)
    } else {
        (hi, lo)
    };
    transit_to(&frame.trav, path, (x, a))?;
    path.push((x, b), true);
    Ok(())
}

/// One lane: the column's segments from bottom to top (`up`) or back, A* around the islands
/// between them.
fn lane(
    frame: &Frame,
    path: &mut CellPath,
    col: &[(i64, i64)],
    x: i64,
    up: bool,
) -> Result<(), CoverError> {
    let mut segs = col.to_vec();
    if !up {
        segs.reverse();
    }
    for (lo, hi) in segs {
        let (a, b) = if up { (lo, hi) } else { (hi, lo) };
        transit_to(&frame.trav, path, (x, a))?;
        path.push((x, b), true);
    }
    Ok(())
}

/// Sweeps one cell, entering from the side nearer the path's end.
fn sweep_cell(
    frame: &Frame,
    path: &mut CellPath,
    cell: &SweepCell,
    forward: bool,
    work: CellWork,
    tol: f64,
    swept: &mut Swept,
) -> Result<(), CoverError> {
    let CellWork {
        mut before,
        mut lanes,
        mut after,
    } = work;
    let here = path.end().unwrap_or((cell.x0, cell.span(cell.x0).0));
    let near = |x: i64, (lo, hi): (i64, i64)| d2(here, (x, lo)).min(d2(here, (x, hi)));
    let left = before
        .first()
        .map(|s| near(s.0, s.1))
        .or_else(|| lanes.first().map(|&c| near(c, cell.span(c))));
    let right = after
        .last()
        .map(|s| near(s.0, s.1))
        .or_else(|| lanes.last().map(|&c| near(c, cell.span(c))));
    // The tour says which critical point the robot comes from, but it arrives by A*: the
    // other side may be nearer.
    let forward = match (left, right) {
        (Some(l), Some(r)) if l != r => l < r,
        _ => forward,
    };
    if !forward {
        lanes.reverse();
        std::mem::swap(&mut before, &mut after);
        before.reverse();
        after.reverse();
    }
    for s in before {
        spur(frame, path, s)?;
    }
    if let Some(&first) = lanes.first() {
        let (lo, hi) = cell.span(first);
        let here = path.end().unwrap_or((first, lo));
        let mut up = d2(here, (first, lo)) <= d2(here, (first, hi));
        for (k, &c) in lanes.iter().enumerate() {
            lane(frame, path, cell.col(c), c, up)?;
            if let Some(&next) = lanes.get(k + 1) {
                let walk = boundary_walk(cell, c, next, up);
                for p in simplify(&frame.trav, &walk, tol).into_iter().skip(1) {
                    path.push(p, true);
                }
                up = !up;
            }
        }
    }
    for s in after {
        spur(frame, path, s)?;
    }
    // Faces of obstacles inside the cell (a chain's joints, islands, notches), in order of
    // distance from where the lanes ended (sorted once: re-choosing the nearest after every
    // spur was quadratic in the faces of a large cell), each only if it still adds enough.
    swept.update(path);
    let here = path.end().unwrap_or((cell.x0, 0));
    let mut faces: Vec<(i64, (i64, i64), i64)> = inner_faces(frame, cell)
        .into_iter()
        .filter(|f| worth(frame, swept, f))
        .collect();
    faces.sort_by_key(|f| (d2(here, (f.0, f.1.0)).min(d2(here, (f.0, f.1.1))), f.0, f.1));
    for f in faces {
        swept.update(path);
        if worth(frame, swept, &f) {
            spur(frame, path, (f.0, f.1))?;
        }
    }
    Ok(())
}

/// Runs of every column of `cell` facing an obstacle to the left (`-1`) or right (`1`), two
/// or more cells long: `(column, run, side)`.
fn inner_faces(frame: &Frame, cell: &SweepCell) -> Vec<(i64, (i64, i64), i64)> {
    let mut out = Vec::new();
    for x in cell.x0..cell.x1() {
        for dx in [-1, 1] {
            for r in facing_runs(frame, cell, x, dx) {
                if r.1 > r.0 {
                    out.push((x, r, dx));
                }
            }
        }
    }
    out
}

/// Whether sweeping a face's run would add enough new cells in the strip beyond it.
fn worth(frame: &Frame, swept: &Swept, &(x, (lo, hi), dx): &(i64, (i64, i64), i64)) -> bool {
    let reach = swept.r.floor() as i64;
    let new: usize = (0..=reach)
        .map(|k| swept.missing(frame, x + dx * k, lo, hi))
        .sum();
    new as f64 > SPUR_WORTH * (hi - lo + 1) as f64
}

/// The boustrophedon plan from `start` (frame cell, legal); `radius` is the tool's half
/// width in cells, `tol` the connectors' simplification tolerance in cells.
pub(crate) fn boustrophedon(
    frame: &Frame,
    start: (i64, i64),
    step: i64,
    radius: f64,
    tol: f64,
) -> Result<BcdPlan, CoverError> {
    let d = decompose(frame);
    let cells = merge_islands(&d, ISLAND_LANES * step);
    let edges: Vec<GraphEdge> = cells
        .iter()
        .map(|c| (c.left, c.right, c.transit_length(&d.vertices)))
        .collect();
    // The tour starts at the critical point nearest the start that has a cell.
    let mut used = vec![false; d.vertices.len()];
    for c in &cells {
        used[c.left] = true;
        used[c.right] = true;
    }
    let sp = [start.0 as f64 + 0.5, start.1 as f64 + 0.5];
    let start_v = (0..d.vertices.len())
        .filter(|&v| used[v])
        .min_by(|&a, &b| {
            let da = (d.vertices[a][0] - sp[0]).hypot(d.vertices[a][1] - sp[1]);
            let db = (d.vertices[b][0] - sp[0]).hypot(d.vertices[b][1] - sp[1]);
            da.total_cmp(&db).then(a.cmp(&b))
        })
        .ok_or(CoverError::NothingToCover)?;
    let tour = euler_tour(d.vertices.len(), &edges, start_v)?;
    let phase = cells
        .iter()
        .map(|c| c.x0)
        .min()
        .unwrap_or(0)
        .rem_euclid(step);
    let mut path = CellPath::default();
    path.push(start, false);
    let mut swept = Swept::new(frame, radius);
    let groups = chains(&cells, d.vertices.len());
    let mut group_of = vec![0; cells.len()];
    for (g, chain) in groups.iter().enumerate() {
        for &k in chain {
            group_of[k] = g;
        }
    }
    let units: Vec<SweepCell> = groups.iter().map(|c| join(&cells, c)).collect();
    let mut covered = vec![false; units.len()];
    let mut order = Vec::with_capacity(units.len());
    for &(e, fwd) in &tour.steps {
        let u = group_of[e];
        if covered[u] {
            continue;
        }
        covered[u] = true;
        order.push(u);
        swept.update(&path);
        let work = cell_work(frame, &units[u], step, phase, &swept);
        sweep_cell(frame, &mut path, &units[u], fwd, work, tol, &mut swept)?;
    }
    path.trim_trailing_transit();
    path.merge_collinear();
    Ok(BcdPlan {
        path,
        decomposition: d,
        cells: units,
        tour,
        order,
    })
}
