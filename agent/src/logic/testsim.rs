//! A tiny ray-cast world for the agent's tests: disc robots on a ternary grid, exact unicycle
//! motion with collision refusal, and a laser that sees walls and other robots.
//!
//! Deliberately independent of the simulator crate (which depends on this one): it is small
//! enough to check by reading.

use cairn_core::raycast::traverse;
use cairn_core::{Cell, Grid, GridGeometry};

use super::avoid::roll;
use super::{LaserScan, Pose2, VelocityCommand};

/// A test world.
pub struct TestWorld {
    pub map: Grid<Cell>,
    pub poses: Vec<Pose2>,
    pub radius: f64,
    /// Motions refused because they would have overlapped a wall or a robot, per robot.
    pub collisions: Vec<u32>,
}

/// A map from rows of text, top row first: `#` wall, `.` free, anything else unknown.
pub fn grid_from_rows(rows: &[&str], resolution: f64) -> Grid<Cell> {
    let h = rows.len();
    let w = rows.iter().map(|r| r.len()).max().unwrap_or(0);
    let g = GridGeometry {
        width: w as u32,
        height: h as u32,
        resolution,
        origin: [0.0, 0.0],
    };
    let mut grid = Grid::filled(g, Cell::Unknown);
    for (ty, row) in rows.iter().enumerate() {
        let y = (h - 1 - ty) as i64;
        for (x, ch) in row.bytes().enumerate() {
            let c = match ch {
                b'#' => Cell::Occupied,
                b'.' => Cell::Free,
                _ => Cell::Unknown,
            };
            if let Some(v) = grid.get_mut(x as i64, y) {
                *v = c;
            }
        }
    }
    grid
}

/// Upsamples a coarse text map so that each character becomes `k × k` cells.
pub fn upsample(coarse: &Grid<Cell>, k: u32) -> Grid<Cell> {
    let g0 = coarse.geometry();
    let g = GridGeometry::new(
        g0.width * k,
        g0.height * k,
        g0.resolution / k as f64,
        g0.origin,
    );
    let mut grid = Grid::filled(g, Cell::Unknown);
    for y in 0..g.height as i64 {
        for x in 0..g.width as i64 {
            let c = *coarse
                .get(x / k as i64, y / k as i64)
                .expect("inside the coarse map");
            *grid.get_mut(x, y).expect("inside") = c;
        }
    }
    grid
}

fn blocks(c: Option<&Cell>) -> bool {
    !matches!(c, Some(Cell::Free))
}

/// Parameter at which the ray `o + t·d` enters the axis-aligned box `[lo, hi]`.
fn ray_box_entry(o: [f64; 2], d: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let mut t0: f64 = 0.0;
    for k in 0..2 {
        if d[k].abs() > 1e-12 {
            let a = (lo[k] - o[k]) / d[k];
            let b = (hi[k] - o[k]) / d[k];
            t0 = t0.max(a.min(b));
        }
    }
    t0
}

impl TestWorld {
    pub fn new(map: Grid<Cell>, poses: Vec<Pose2>, radius: f64) -> Self {
        let n = poses.len();
        Self {
            map,
            poses,
            radius,
            collisions: vec![0; n],
        }
    }

    /// Whether a disc at `(x, y)` overlaps a non-free cell or another robot than `me`.
    pub fn overlaps(&self, me: usize, x: f64, y: f64) -> bool {
        let g = self.map.geometry();
        let res = g.resolution;
        let (cx, cy) = g.world_to_cell(x, y);
        let k = (self.radius / res).ceil() as i64 + 1;
        for j in cy - k..=cy + k {
            for i in cx - k..=cx + k {
                if !blocks(self.map.get(i, j)) {
                    continue;
                }
                let x0 = g.origin[0] + i as f64 * res;
                let y0 = g.origin[1] + j as f64 * res;
                let dx = (x0 - x).max(0.0).max(x - (x0 + res));
                let dy = (y0 - y).max(0.0).max(y - (y0 + res));
                if dx.hypot(dy) < self.radius {
                    return true;
                }
            }
        }
        self.poses
            .iter()
            .enumerate()
            .any(|(j, p)| j != me && (p.x - x).hypot(p.y - y) < 2.0 * self.radius)
    }

    /// Moves every robot by its command for `dt` seconds, in 10 sub-steps; a sub-step that
    /// would overlap something is refused and counted.
    pub fn step(&mut self, dt: f64, cmds: &[VelocityCommand]) {
        for (i, c) in cmds.iter().enumerate() {
            let mut refused = false;
            for _ in 0..10 {
                let next = roll(self.poses[i], *c, dt / 10.0);
                if self.overlaps(i, next.x, next.y) {
                    refused = true;
                    break;
                }
                self.poses[i] = next;
            }
            if refused {
                self.collisions[i] += 1;
            }
        }
    }

    /// A scan from robot `me`: `beams` beams over the full circle, up to `range_max`.
    pub fn scan(&self, me: usize, beams: usize, range_max: f64) -> LaserScan {
        self.scan_at(me, self.poses[me], beams, range_max)
    }

    /// The scan of robot `me`'s laser mounted at `mount` on its body.
    pub fn scan_mounted(&self, me: usize, mount: Pose2, beams: usize, range_max: f64) -> LaserScan {
        self.scan_at(me, self.poses[me].compose(mount), beams, range_max)
    }

    fn scan_at(&self, me: usize, p: Pose2, beams: usize, range_max: f64) -> LaserScan {
        let g = *self.map.geometry();
        let inc = std::f64::consts::TAU / beams as f64;
        let mut ranges = Vec::with_capacity(beams);
        for b in 0..beams {
            let a = p.yaw - std::f64::consts::PI + b as f64 * inc;
            let d = [a.cos(), a.sin()];
            let end = [p.x + range_max * d[0], p.y + range_max * d[1]];
            let mut hit = f64::INFINITY;
            traverse(
                g.world_to_grid(p.x, p.y),
                g.world_to_grid(end[0], end[1]),
                |x, y| {
                    if blocks(self.map.get(x, y)) {
                        let lo = [
                            g.origin[0] + x as f64 * g.resolution,
                            g.origin[1] + y as f64 * g.resolution,
                        ];
                        let hi = [lo[0] + g.resolution, lo[1] + g.resolution];
                        hit = ray_box_entry([p.x, p.y], d, lo, hi);
                        false
                    } else {
                        true
                    }
                },
            );
            for (j, q) in self.poses.iter().enumerate() {
                if j == me {
                    continue;
                }
                // Ray–circle intersection.
                let oc = [p.x - q.x, p.y - q.y];
                let bq = oc[0] * d[0] + oc[1] * d[1];
                let cq = oc[0] * oc[0] + oc[1] * oc[1] - self.radius * self.radius;
                let disc = bq * bq - cq;
                if disc >= 0.0 {
                    let t = -bq - disc.sqrt();
                    if t > 0.0 && t < hit {
                        hit = t;
                    }
                }
            }
            ranges.push(if hit <= range_max {
                hit as f32
            } else {
                f32::INFINITY
            });
        }
        LaserScan {
            angle_min: -std::f64::consts::PI,
            angle_increment: inc,
            range_max,
            ranges,
        }
    }

    /// Free cells 4-connected to the cell at `from` (the space a complete exploration maps).
    pub fn connected_free(&self, from: [f64; 2]) -> Vec<(i64, i64)> {
        let g = *self.map.geometry();
        let ok = |x: i64, y: i64| matches!(self.map.get(x, y), Some(Cell::Free));
        let (sx, sy) = g.world_to_cell(from[0], from[1]);
        let mut seen = vec![false; g.len()];
        let mut stack = vec![(sx, sy)];
        let mut out = Vec::new();
        while let Some((x, y)) = stack.pop() {
            let Some(i) = g.index(x, y) else { continue };
            if seen[i] || !ok(x, y) {
                continue;
            }
            seen[i] = true;
            out.push((x, y));
            stack.extend([(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)]);
        }
        out
    }
}
