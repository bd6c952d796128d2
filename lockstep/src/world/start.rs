//! Start placement and the footprint-reachable region of a world.

use std::cell::OnceCell;
use std::collections::VecDeque;

use cairn_core::{Grid, GridGeometry};
use rand::Rng;
use serde::Deserialize;

use super::WorldError;
use super::vehicle::Blocked;
use cairn_core::geom::Pose2;

/// How robots are placed at the start.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, tag = "mode", rename_all = "snake_case")]
pub enum StartConfig {
    /// A team deployed from one entry point: a square lattice of robots around a free spot, all
    /// in one connected region, yaw 0.
    Auto {
        /// The entry point, world metres; the nearest free footprint position is used. `None`
        /// picks a free footprint position uniformly at random from the start stream of the
        /// root seed.
        #[serde(default)]
        near: Option<[f64; 2]>,
        /// Free gap between two robots' bodies, and twice the free gap to walls, metres.
        /// `None`: the footprint radius.
        #[serde(default)]
        gap: Option<f64>,
    },
    /// Explicit poses `[x m, y m, yaw rad]`, one per robot.
    Fixed {
        /// The poses.
        poses: Vec<[f64; 3]>,
    },
}

impl Default for StartConfig {
    fn default() -> Self {
        StartConfig::Auto {
            near: None,
            gap: None,
        }
    }
}

/// Whether cell `(x, y)` is in the grid and its centre a legal position for a disc of radius
/// `r`: the one test of where a robot may stand that placement, the coverage denominator and
/// the coverage bound share.
pub(crate) fn legal_centre(blocked: &Blocked, r: f64, x: i64, y: i64) -> bool {
    let g = blocked.geometry();
    let c = g.cell_center(x, y);
    g.contains(x, y) && !blocked.disc_hits(c[0], c[1], r)
}

/// Cells whose centre is a legal position for a disc of radius `r`, 4-connected to `seed`,
/// in breadth-first order.
fn component(blocked: &Blocked, r: f64, seed: (i64, i64)) -> (Vec<bool>, Vec<usize>) {
    let g = *blocked.geometry();
    let mut inside = vec![false; g.len()];
    let mut order = Vec::new();
    let legal = |x: i64, y: i64| legal_centre(blocked, r, x, y);
    let Some(si) = g.index(seed.0, seed.1) else {
        return (inside, order);
    };
    if !legal(seed.0, seed.1) {
        return (inside, order);
    }
    let mut queue = VecDeque::from([si]);
    inside[si] = true;
    while let Some(i) = queue.pop_front() {
        order.push(i);
        let (x, y) = g.coords(i);
        let (x, y) = (i64::from(x), i64::from(y));
        for (nx, ny) in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)] {
            if let Some(ni) = g.index(nx, ny)
                && !inside[ni]
                && legal(nx, ny)
            {
                inside[ni] = true;
                queue.push_back(ni);
            }
        }
    }
    (inside, order)
}

/// The cells whose centre is a legal position for a disc of radius `r`, 4-connected to the
/// cell of world `start`: where a robot starting there can put its centre.
pub(crate) fn centres(
    blocked: &Blocked,
    r: f64,
    start: [f64; 2],
) -> Result<Grid<bool>, WorldError> {
    let g = *blocked.geometry();
    let (inside, order) = component(blocked, r, g.world_to_cell(start[0], start[1]));
    if order.is_empty() {
        return Err(WorldError::PointBlocked {
            x: start[0],
            y: start[1],
        });
    }
    Grid::from_vec(g, inside).ok_or(WorldError::GeometryMismatch)
}

/// The free cells a disc of radius `r` overlaps with its centre anywhere in `region` (a mask of
/// centre cells): cells whose square comes within `r` of a region cell's centre.
///
/// Overlap, not "centre within `r`": region centres sit at least `r` from every blocking
/// cell's square, so with the centre test the strip of cells along every wall stays outside
/// whenever `r` is not a whole number of cells plus a half (a 0.235 m disc on 0.05 m cells
/// left every wall-side cell out). A cell behind a wall is never overlapped, since the wall's
/// cells lie between it and every centre.
pub(crate) fn reachable_from_region(blocked: &Blocked, r: f64, region: &[bool]) -> Vec<bool> {
    let g = *blocked.geometry();
    let rc = r / g.resolution;
    let reach = (rc + 0.5).floor() as i64;
    let near = |d: i64| (d.abs() as f64 - 0.5).max(0.0);
    let offsets: Vec<(i64, i64)> = (-reach..=reach)
        .flat_map(|dy| (-reach..=reach).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| near(dx).hypot(near(dy)) <= rc)
        .collect();
    let mut out = vec![false; g.len()];
    for i in (0..g.len()).filter(|&i| region.get(i).copied().unwrap_or(false)) {
        let (x, y) = g.coords(i);
        for (dx, dy) in &offsets {
            let (nx, ny) = (i64::from(x) + dx, i64::from(y) + dy);
            if let Some(ni) = g.index(nx, ny)
                && !blocked.at(nx, ny)
            {
                out[ni] = true;
            }
        }
    }
    out
}

/// The largest set of cells whose centres are legal for a disc of radius `r` and 4-connected
/// (the first found of equal ones, in row-major order), as a mask.
pub(crate) fn largest_region(blocked: &Blocked, r: f64) -> Vec<bool> {
    let g = *blocked.geometry();
    let mut label = vec![0u32; g.len()];
    let (mut best, mut best_size, mut next) = (0u32, 0usize, 0u32);
    let mut queue = VecDeque::new();
    for s in 0..g.len() {
        let (sx, sy) = g.coords(s);
        if label[s] != 0 || !legal_centre(blocked, r, i64::from(sx), i64::from(sy)) {
            continue;
        }
        next += 1;
        label[s] = next;
        queue.push_back(s);
        let mut size = 0;
        while let Some(i) = queue.pop_front() {
            size += 1;
            let (x, y) = g.coords(i);
            let (x, y) = (i64::from(x), i64::from(y));
            for (nx, ny) in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)] {
                if let Some(ni) = g.index(nx, ny)
                    && label[ni] == 0
                    && legal_centre(blocked, r, nx, ny)
                {
                    label[ni] = next;
                    queue.push_back(ni);
                }
            }
        }
        if size > best_size {
            (best, best_size) = (next, size);
        }
    }
    label.iter().map(|&l| l != 0 && l == best).collect()
}

/// The in-grid cell nearest to `cell` (breadth-first over the grid) whose centre is a legal
/// position for a disc of radius `r`.
fn nearest_legal(blocked: &Blocked, r: f64, cell: (i64, i64)) -> Option<(i64, i64)> {
    let g = *blocked.geometry();
    let cx = cell.0.clamp(0, i64::from(g.width) - 1);
    let cy = cell.1.clamp(0, i64::from(g.height) - 1);
    let legal = |x: i64, y: i64| legal_centre(blocked, r, x, y);
    let max_ring = i64::from(g.width.max(g.height));
    for ring in 0..=max_ring {
        // Visit the ring's cells in a fixed order so ties resolve the same way every run.
        for dy in -ring..=ring {
            for dx in -ring..=ring {
                if dx.abs() != ring && dy.abs() != ring {
                    continue;
                }
                let (x, y) = (cx + dx, cy + dy);
                if g.contains(x, y) && legal(x, y) {
                    return Some((x, y));
                }
            }
        }
    }
    None
}

/// Square-lattice positions around `anchor`, nearest first, inside its connected region.
fn lattice(
    blocked: &Blocked,
    r: f64,
    gap: f64,
    anchor: (i64, i64),
    robots: usize,
) -> Option<Vec<Pose2>> {
    let g: GridGeometry = *blocked.geometry();
    let body = r + 0.5 * gap;
    let (inside, _) = component(blocked, body, anchor);
    let centre = g.cell_center(anchor.0, anchor.1);
    let pitch = 2.0 * r + gap;
    let span = ((g.width.max(g.height) as f64 * g.resolution) / pitch).ceil() as i64 + 1;
    let mut placed: Vec<Pose2> = Vec::with_capacity(robots);
    // Grow the lattice ring by ring (Chebyshev rings, each sorted by distance then by a fixed
    // index order), so the team stays compact and the order is reproducible.
    for ring in 0..=span {
        let mut cells: Vec<(i64, i64)> = Vec::new();
        for j in -ring..=ring {
            for i in -ring..=ring {
                if i.abs() == ring || j.abs() == ring {
                    cells.push((i, j));
                }
            }
        }
        cells.sort_by_key(|&(i, j)| (i * i + j * j, j, i));
        for (i, j) in cells {
            let x = centre[0] + i as f64 * pitch;
            let y = centre[1] + j as f64 * pitch;
            let (gx, gy) = g.world_to_cell(x, y);
            let in_region = g.index(gx, gy).is_some_and(|k| inside[k]);
            if in_region && !blocked.disc_hits(x, y, body) {
                placed.push(Pose2::wrapped(x, y, 0.0));
                if placed.len() == robots {
                    return Some(placed);
                }
            }
        }
    }
    None
}

/// The start poses for `robots` robots of radius `r`.
pub(crate) fn place<R: Rng + ?Sized>(
    blocked: &Blocked,
    r: f64,
    robots: usize,
    config: &StartConfig,
    rng: &mut R,
) -> Result<Vec<Pose2>, WorldError> {
    match config {
        StartConfig::Fixed { poses } => {
            if poses.len() != robots {
                return Err(WorldError::Placement {
                    robots,
                    reason: format!("{} fixed poses given", poses.len()),
                });
            }
            let poses: Vec<Pose2> = poses
                .iter()
                .map(|p| Pose2::wrapped(p[0], p[1], p[2]))
                .collect();
            for (i, p) in poses.iter().enumerate() {
                let overlaps_earlier = poses[..i].iter().any(|q| q.distance(p) < 2.0 * r);
                if !p.is_finite() || blocked.disc_hits(p.x, p.y, r) || overlaps_earlier {
                    return Err(WorldError::StartBlocked { robot: i });
                }
            }
            Ok(poses)
        }
        StartConfig::Auto {
            near,
            gap: Some(gap),
        } => place_auto(blocked, r, robots, (*near, *gap), &OnceCell::new(), rng),
        StartConfig::Auto { near, gap: None } => {
            // The default gap is the footprint radius; where that does not fit (a maze of
            // corridors barely wider than two robots' gaps), the team lines up closer.
            let mut last = None;
            // One largest region serves every gap tried.
            let region = OnceCell::new();
            for gap in [r, 0.5 * r, 0.25 * r] {
                match place_auto(blocked, r, robots, (*near, gap), &region, rng) {
                    Ok(p) => return Ok(p),
                    Err(e) => last = Some(e),
                }
            }
            Err(last.unwrap_or(WorldError::Placement {
                robots,
                reason: "no free spot large enough".into(),
            }))
        }
    }
}

/// [`StartConfig::Auto`] with a given entry point and gap; `region` caches
/// [`largest_region`] for radius `r` (computed only when there is no entry point).
fn place_auto<R: Rng + ?Sized>(
    blocked: &Blocked,
    r: f64,
    robots: usize,
    (near, gap): (Option<[f64; 2]>, f64),
    region: &OnceCell<Vec<bool>>,
    rng: &mut R,
) -> Result<Vec<Pose2>, WorldError> {
    if !(gap.is_finite() && gap >= 0.0) {
        return Err(WorldError::InvalidConfig(format!(
            "start.gap must be >= 0 (got {gap})"
        )));
    }
    let body = r + 0.5 * gap;
    let g = *blocked.geometry();
    if let Some(p) = near {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(WorldError::InvalidConfig(
                "start.near must be finite".into(),
            ));
        }
        let anchor =
            nearest_legal(blocked, body, g.world_to_cell(p[0], p[1])).ok_or_else(|| {
                WorldError::Placement {
                    robots,
                    reason: "no free spot large enough".into(),
                }
            })?;
        return lattice(blocked, r, gap, anchor, robots).ok_or_else(|| WorldError::Placement {
            robots,
            reason: "the region around the entry point is too small".into(),
        });
    }
    // A deployment enters where the robots can drive the most: anchors are drawn from the
    // largest region a robot can drive in, never from a pocket (on a cave map one random start
    // in five fell in a pocket whose reachable space was all in sight at t = 0).
    let region = region.get_or_init(|| largest_region(blocked, r));
    let legal: Vec<usize> = (0..g.len())
        .filter(|&i| {
            let (x, y) = g.coords(i);
            region[i] && legal_centre(blocked, body, i64::from(x), i64::from(y))
        })
        .collect();
    if legal.is_empty() {
        return Err(WorldError::Placement {
            robots,
            reason: "no free spot large enough".into(),
        });
    }
    // A random spot may fall in a closet too small for the team; a few seeded retries
    // keep the choice reproducible while avoiding that.
    for _ in 0..16 {
        let k = legal[rng.random_range(0..legal.len())];
        let (x, y) = g.coords(k);
        if let Some(p) = lattice(blocked, r, gap, (i64::from(x), i64::from(y)), robots) {
            return Ok(p);
        }
    }
    Err(WorldError::Placement {
        robots,
        reason: "no region found that fits the team".into(),
    })
}
