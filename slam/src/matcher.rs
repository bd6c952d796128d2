//! Scan-to-map matching: an exhaustive correlative search made fast by branch and bound over a
//! stack of max-pooled grids (Olson, "Real-Time Correlative Scan Matching", ICRA 2009; the
//! bound as in Hess, Kohler, Rapp and Andor, "Real-Time Loop Closure in 2D LIDAR SLAM",
//! ICRA 2016), then Gauss-Newton on the bilinearly interpolated map (Kohlbrecher, von Stryk,
//! Meyer and Klingauf, "A Flexible and Scalable SLAM System with Full 3D Motion Estimation",
//! SSRR 2011).
//!
//! Points are in the robot frame; the grid is a submap's, in the submap's frame. Matching runs on
//! a [`Field`]: the submap's occupied cells blurred by a Gaussian of the range noise (Olson's
//! rasterised lookup table), so a point near a wall scores nearly as well as one on it and the
//! Gauss-Newton basin is several cells wide. A score is the mean field value at the points.

use cairn_core::{Pose2, wrap_angle};
use nalgebra::{Matrix3, Vector3};

use crate::grid::{Bounds, ProbabilityGrid};
use crate::se2::transform;

/// Deepest level of the max-pooled stack: windows of up to 2⁷ = 128 cells.
const MAX_DEPTH: usize = 7;
/// Sub-cell positions per axis the field places an occupied cell's Gaussian at.
const SUB: usize = 8;
/// Times a Gauss-Newton step is halved before the refinement stops.
const HALVINGS: usize = 5;
/// A window of the lattice, `lo` included, `size` cells wide and high, one byte per cell.
#[derive(Debug, Clone)]
struct Level {
    lo: [i64; 2],
    size: [i64; 2],
    cells: Vec<u8>,
}

impl Level {
    #[inline]
    fn get(&self, x: i64, y: i64) -> u8 {
        let (dx, dy) = (x - self.lo[0], y - self.lo[1]);
        if dx < 0 || dy < 0 || dx >= self.size[0] || dy >= self.size[1] {
            return 0;
        }
        self.cells[(dy * self.size[0] + dx) as usize]
    }
}

/// The matching field of a region of a submap: at each cell, `exp(−d² / 2σ²)` with `d` the
/// distance from the cell's centre to the nearest occupied cell's hits (log-odds > 0; the hits'
/// mean position in the cell, to an eighth of a cell), in 1/255 steps; 0 far from anything
/// occupied and outside the region.
#[derive(Debug, Clone)]
pub struct Field {
    resolution: f64,
    level: Level,
}

/// The Gaussians a [`Field`] stamps around occupied cells: one kernel per sub-cell position of
/// a cell's hits (SUB × SUB of them), each the Gaussian's value at the neighbouring cells'
/// centres. It depends only on σ and the cell size, so the mapper makes it once per σ instead
/// of at every match.
#[derive(Debug, Clone)]
pub struct Blur {
    resolution: f64,
    radius: i64,
    kernels: Vec<Vec<(i64, i64, u8)>>,
}

impl Blur {
    /// The kernels of a Gaussian of `sigma` metres on cells of `resolution` metres.
    pub fn new(sigma: f64, resolution: f64) -> Self {
        let sigma_cells = (sigma / resolution).max(0.25);
        let radius = (3.0 * sigma_cells).ceil() as i64 + 1;
        let kernels = (0..SUB * SUB)
            .map(|k| {
                let sx = ((k % SUB) as f64 + 0.5) / SUB as f64;
                let sy = ((k / SUB) as f64 + 0.5) / SUB as f64;
                (-radius..=radius)
                    .flat_map(|dy| (-radius..=radius).map(move |dx| (dx, dy)))
                    .filter_map(|(dx, dy)| {
                        let ex = dx as f64 + 0.5 - sx;
                        let ey = dy as f64 + 0.5 - sy;
                        let g = (-(ex * ex + ey * ey) / (2.0 * sigma_cells * sigma_cells)).exp();
                        let v = (g * 255.0).round() as u8;
                        (v > 0).then_some((dx, dy, v))
                    })
                    .collect()
            })
            .collect();
        Blur {
            resolution,
            radius,
            kernels,
        }
    }
}

impl Field {
    /// The field of `grid` over `region` (clipped to the grid), blurred by `blur` (made for the
    /// grid's cell size).
    pub fn new(grid: &ProbabilityGrid, region: Bounds, blur: &Blur) -> Self {
        debug_assert!((blur.resolution - grid.resolution()).abs() < 1e-12);
        let b = grid.bounds();
        let lo = [region.lo[0].max(b.lo[0]), region.lo[1].max(b.lo[1])];
        let hi = [
            region.hi[0].min(b.hi[0]).max(lo[0]),
            region.hi[1].min(b.hi[1]).max(lo[1]),
        ];
        let size = [hi[0] - lo[0], hi[1] - lo[1]];
        let mut cells = vec![0u8; (size[0] * size[1]) as usize];
        let (radius, kernels) = (blur.radius, &blur.kernels);
        // Occupied cells within `radius` of the region contribute.
        for y in lo[1] - radius..hi[1] + radius {
            for x in lo[0] - radius..hi[0] + radius {
                if grid.logodds([x, y]) <= 0.0 {
                    continue;
                }
                let [sx, sy] = grid.spot([x, y]);
                let q = |v: f64| ((v * SUB as f64) as usize).min(SUB - 1);
                for &(dx, dy, v) in &kernels[q(sy) * SUB + q(sx)] {
                    let (cx, cy) = (x + dx - lo[0], y + dy - lo[1]);
                    if cx < 0 || cy < 0 || cx >= size[0] || cy >= size[1] {
                        continue;
                    }
                    let c = &mut cells[(cy * size[0] + cx) as usize];
                    *c = (*c).max(v);
                }
            }
        }
        Field {
            resolution: grid.resolution(),
            level: Level { lo, size, cells },
        }
    }

    /// The field's value at a lattice cell, in `[0, 1]`.
    #[inline]
    pub fn value(&self, c: [i64; 2]) -> f32 {
        self.level.get(c[0], c[1]) as f32 / 255.0
    }

    /// Metres per cell.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
}

/// The region a search must see: the cells of `points` placed at `center`, widened by the
/// window and a margin of `margin` cells.
pub fn region(points: &[[f64; 2]], window: &Window, resolution: f64, margin: i64) -> Bounds {
    let mut lo = [i64::MAX, i64::MAX];
    let mut hi = [i64::MIN, i64::MIN];
    let reach = window.linear / resolution;
    for p in points {
        let r = p[0].hypot(p[1]);
        // A point at range r sweeps r·angular sideways over the headings searched.
        let sweep = (r * window.angular.min(std::f64::consts::PI)) / resolution;
        let q = transform(window.center, *p);
        let c = [q[0] / resolution, q[1] / resolution];
        let grow = reach + sweep + margin as f64;
        lo = [
            lo[0].min((c[0] - grow).floor() as i64),
            lo[1].min((c[1] - grow).floor() as i64),
        ];
        hi = [
            hi[0].max((c[0] + grow).ceil() as i64 + 1),
            hi[1].max((c[1] + grow).ceil() as i64 + 1),
        ];
    }
    if points.is_empty() {
        return Bounds {
            lo: [0, 0],
            hi: [0, 0],
        };
    }
    Bounds { lo, hi }
}

/// The next level of a stack: at each cell the maximum of `prev` over `[x, x + 2d) × [y, y + 2d)`
/// (as `prev` holds `d`-wide maxima, four of its cells), starting `d` cells lower. Separable:
/// a pass along rows, then one along columns, over a copy of `prev` padded with zeros.
fn pool(prev: &Level, d: i64) -> Level {
    let (d, pw, ph) = (d as usize, prev.size[0] as usize, prev.size[1] as usize);
    let (w, h) = (pw + d, ph + d);
    // Rows: out x covers prev x - d and x (prev's own coordinates), zero outside.
    let mut rows = vec![0u8; w * ph];
    for y in 0..ph {
        let src = &prev.cells[y * pw..(y + 1) * pw];
        let dst = &mut rows[y * w..(y + 1) * w];
        for (x, v) in dst.iter_mut().enumerate() {
            let a = if x >= d && x - d < pw { src[x - d] } else { 0 };
            let b = if x < pw { src[x] } else { 0 };
            *v = a.max(b);
        }
    }
    let mut cells = vec![0u8; w * h];
    for y in 0..h {
        let dst = &mut cells[y * w..(y + 1) * w];
        if y >= d && y - d < ph {
            dst.copy_from_slice(&rows[(y - d) * w..(y - d + 1) * w]);
        }
        if y < ph {
            for (v, &b) in dst.iter_mut().zip(&rows[y * w..(y + 1) * w]) {
                *v = (*v).max(b);
            }
        }
    }
    Level {
        lo: [prev.lo[0] - d as i64, prev.lo[1] - d as i64],
        size: [w as i64, h as i64],
        cells,
    }
}

/// A field (level 0) and, at level `h`, the maximum over each `2^h × 2^h` window starting at a
/// cell: an upper bound of the score of every candidate in a block.
#[derive(Debug, Clone)]
pub struct MaxStack {
    resolution: f64,
    levels: Vec<Level>,
}

impl MaxStack {
    /// The stack of a field with levels `0..=depth` (at most 7).
    pub fn new(field: &Field, depth: usize) -> Self {
        let mut levels = vec![field.level.clone()];
        for h in 1..=depth.min(MAX_DEPTH) {
            let next = pool(&levels[h - 1], 1i64 << (h - 1));
            levels.push(next);
        }
        MaxStack {
            resolution: field.resolution,
            levels,
        }
    }

    /// The depth a search of `window` needs: blocks as wide as the window.
    pub fn depth_for(window: &Window, resolution: f64) -> usize {
        let w = (window.linear / resolution).ceil().max(0.0) as i64;
        let mut d = 0;
        while d < MAX_DEPTH && (1i64 << d) < 2 * w + 1 {
            d += 1;
        }
        d
    }

    /// Bytes held.
    pub fn memory(&self) -> usize {
        self.levels.iter().map(|l| l.cells.len()).sum()
    }
}

/// Where to look: around `center` (a pose in the grid's frame), up to `linear` metres in x and
/// y and `angular` radians in heading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// The prediction.
    pub center: Pose2,
    /// Half-width of the square of positions searched, metres.
    pub linear: f64,
    /// Half-width of the headings searched, radians.
    pub angular: f64,
}

/// A match: the pose of the robot in the grid's frame and its score in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// The robot's pose in the grid's frame.
    pub pose: Pose2,
    /// Mean occupancy probability at the scan's points.
    pub score: f32,
}

/// The heading step at which the farthest point moves by at most one cell (Hess et al., eq. 7),
/// with points considered out to `range` metres.
pub fn angular_step(resolution: f64, range: f64) -> f64 {
    let d = range.max(resolution * 2.0);
    let c = 1.0 - resolution * resolution / (2.0 * d * d);
    c.clamp(-1.0, 1.0).acos()
}

/// The best pose in `window` whose score reaches `min_score`, by branch and bound: exhaustive in
/// result, it visits blocks of `2^h × 2^h` candidates in order of their bound and skips those
/// whose bound cannot beat the best leaf found. `step` is the heading step (see
/// [`angular_step`]).
pub fn search(
    stack: &MaxStack,
    points: &[[f64; 2]],
    window: Window,
    step: f64,
    min_score: f32,
) -> Option<Match> {
    if points.is_empty() || step.is_nan() || step <= 0.0 {
        return None;
    }
    let r = stack.resolution;
    let w = (window.linear / r).ceil().max(0.0) as i64;
    let depth = MaxStack::depth_for(&window, r).min(stack.levels.len() - 1);
    let na = (window.angular / step).ceil().max(0.0) as i64;
    let n = points.len();
    // Cells of the points at offset (0, 0), per heading.
    let mut cells: Vec<[i64; 2]> = Vec::with_capacity(n * (2 * na + 1) as usize);
    let mut yaws = Vec::with_capacity((2 * na + 1) as usize);
    for k in -na..=na {
        let yaw = window.center.yaw + k as f64 * step;
        let p = Pose2::new(window.center.x, window.center.y, yaw);
        for &pt in points {
            let q = transform(p, pt);
            cells.push([(q[0] / r).floor() as i64, (q[1] / r).floor() as i64]);
        }
        yaws.push(yaw);
    }
    let score = |level: usize, a: usize, ox: i64, oy: i64| -> u32 {
        let l = &stack.levels[level];
        cells[a * n..(a + 1) * n]
            .iter()
            .map(|c| l.get(c[0] + ox, c[1] + oy) as u32)
            .sum()
    };
    let block = 1i64 << depth;
    let mut top = Vec::new();
    for a in 0..yaws.len() {
        let mut ox = -w;
        while ox <= w {
            let mut oy = -w;
            while oy <= w {
                top.push(Candidate {
                    a,
                    ox,
                    oy,
                    score: score(depth, a, ox, oy),
                });
                oy += block;
            }
            ox += block;
        }
    }
    let threshold = (min_score.clamp(0.0, 1.0) * 255.0 * n as f32).ceil() as u32;
    let mut best: Option<Candidate> = None;
    let mut best_score = threshold.saturating_sub(1);
    descend(&mut top, depth, w, &score, &mut best, &mut best_score);
    best.map(|c| Match {
        pose: Pose2::wrapped(
            window.center.x + c.ox as f64 * r,
            window.center.y + c.oy as f64 * r,
            yaws[c.a],
        ),
        score: c.score as f32 / (255.0 * n as f32),
    })
}

#[derive(Debug, Clone, Copy)]
struct Candidate {
    a: usize,
    ox: i64,
    oy: i64,
    score: u32,
}

fn descend(
    candidates: &mut [Candidate],
    level: usize,
    w: i64,
    score: &impl Fn(usize, usize, i64, i64) -> u32,
    best: &mut Option<Candidate>,
    best_score: &mut u32,
) {
    candidates.sort_unstable_by_key(|c| std::cmp::Reverse(c.score));
    for c in candidates.iter() {
        if c.score <= *best_score {
            break;
        }
        if level == 0 {
            *best_score = c.score;
            *best = Some(*c);
            continue;
        }
        let d = 1i64 << (level - 1);
        let mut children = Vec::with_capacity(4);
        for (dx, dy) in [(0, 0), (d, 0), (0, d), (d, d)] {
            let (ox, oy) = (c.ox + dx, c.oy + dy);
            if ox <= w && oy <= w {
                children.push(Candidate {
                    a: c.a,
                    ox,
                    oy,
                    score: score(level - 1, c.a, ox, oy),
                });
            }
        }
        descend(&mut children, level - 1, w, score, best, best_score);
    }
}

/// Gauss-Newton settings for [`refine`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refine {
    /// Iterations at most.
    pub iterations: usize,
    /// Weight pulling the position towards the prior, per m² (0: none).
    pub translation_weight: f64,
    /// Weight pulling the heading towards the prior, per rad² (0: none).
    pub rotation_weight: f64,
}

/// The refined pose, its score, and the cost it minimised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    /// The match.
    pub matched: Match,
    /// The minimised cost: `Σ (1 − M)²` plus the pull towards the prior.
    pub cost: f64,
}

/// Bilinear interpolation of the field at a point and its gradient (per metre), cell centres as
/// the samples.
#[inline]
fn interpolate(field: &Field, p: [f64; 2]) -> (f64, [f64; 2]) {
    let r = field.resolution;
    let gx = p[0] / r - 0.5;
    let gy = p[1] / r - 0.5;
    let (x0, y0) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - x0, gy - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let m = |x: i64, y: i64| field.level.get(x, y) as f64 / 255.0;
    let (m00, m10, m01, m11) = (m(x0, y0), m(x0 + 1, y0), m(x0, y0 + 1), m(x0 + 1, y0 + 1));
    let v = (1.0 - fy) * ((1.0 - fx) * m00 + fx * m10) + fy * ((1.0 - fx) * m01 + fx * m11);
    let dx = ((1.0 - fy) * (m10 - m00) + fy * (m11 - m01)) / r;
    let dy = ((1.0 - fx) * (m01 - m00) + fx * (m11 - m10)) / r;
    (v, [dx, dy])
}

/// Gauss-Newton from `start` (a pose in the field's frame) on `Σ (1 − M(Sᵢ(ξ)))²`, plus the pull
/// towards `prior` (the odometry's prediction) its weights set: it decides the directions the
/// map leaves free, such as along a featureless corridor; stops when a step moves less than a thousandth of
/// a cell. The score is the mean interpolated probability at the end.
pub fn refine(
    field: &Field,
    points: &[[f64; 2]],
    start: Pose2,
    prior: Pose2,
    cfg: &Refine,
) -> Refined {
    let mut xi = Vector3::new(start.x, start.y, start.yaw);
    let pull = |xi: &Vector3<f64>| {
        cfg.translation_weight * ((xi[0] - prior.x).powi(2) + (xi[1] - prior.y).powi(2))
            + cfg.rotation_weight * wrap_angle(xi[2] - prior.yaw).powi(2)
    };
    let eps = field.resolution * 1e-3;
    let evaluate = |xi: &Vector3<f64>| {
        let (s, c) = xi[2].sin_cos();
        let mut h = Matrix3::zeros();
        let mut g = Vector3::zeros();
        let mut sum_m = 0.0;
        let mut sum_r2 = 0.0;
        for p in points {
            let q = [xi[0] + c * p[0] - s * p[1], xi[1] + s * p[0] + c * p[1]];
            let (m, grad) = interpolate(field, q);
            let r = 1.0 - m;
            // ∂r/∂ξ = −∇M · ∂S/∂ξ.
            let dq_dth = [-s * p[0] - c * p[1], c * p[0] - s * p[1]];
            let j = Vector3::new(
                -grad[0],
                -grad[1],
                -(grad[0] * dq_dth[0] + grad[1] * dq_dth[1]),
            );
            h += j * j.transpose();
            g += j * r;
            sum_m += m;
            sum_r2 += r * r;
        }
        (h, g, sum_m, sum_r2)
    };
    let n = points.len().max(1) as f64;
    let mut last = evaluate(&xi);
    for _ in 0..cfg.iterations {
        let (h_map, g_map, _, _) = last;
        let mut h = h_map;
        let mut g = g_map;
        h[(0, 0)] += cfg.translation_weight;
        h[(1, 1)] += cfg.translation_weight;
        h[(2, 2)] += cfg.rotation_weight;
        g[0] += cfg.translation_weight * (xi[0] - prior.x);
        g[1] += cfg.translation_weight * (xi[1] - prior.y);
        g[2] += cfg.rotation_weight * wrap_angle(xi[2] - prior.yaw);
        let Some(step) = h.cholesky().map(|c| c.solve(&(-g))) else {
            break;
        };
        if !step.iter().all(|v| v.is_finite()) {
            break;
        }
        // Accept only steps that lower the cost, halving a step that does not (Gauss-Newton
        // on a piecewise-bilinear map overshoots where the curvature changes within a cell).
        let current = last.3 + pull(&xi);
        let mut step = step;
        let mut taken = None;
        for _ in 0..HALVINGS {
            let next = xi + step;
            let trial = evaluate(&next);
            if trial.3 + pull(&next) <= current {
                taken = Some((next, trial));
                break;
            }
            step *= 0.5;
        }
        let Some((next, trial)) = taken else { break };
        xi = next;
        last = trial;
        if step[0].hypot(step[1]) < eps && step[2].abs() < 1e-5 {
            break;
        }
    }
    Refined {
        matched: Match {
            pose: Pose2::wrapped(xi[0], xi[1], xi[2]),
            score: (last.2 / n) as f32,
        },
        cost: last.3 + pull(&xi),
    }
}

/// How a pose fits a submap: the fraction of points on observed cells, and the mean field value
/// over those points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Fraction of the points whose cell was observed.
    pub overlap: f32,
    /// Mean field value over those points (0 if none).
    pub score: f32,
}

/// The [`Fit`] of `points` (robot frame) at `pose` (the submap's frame).
pub fn fit(grid: &ProbabilityGrid, field: &Field, points: &[[f64; 2]], pose: Pose2) -> Fit {
    let (mut known, mut sum) = (0usize, 0.0f32);
    for p in points {
        let c = grid.cell_of(transform(pose, *p));
        if grid.known(c) {
            known += 1;
            sum += field.value(c);
        }
    }
    Fit {
        overlap: known as f32 / points.len().max(1) as f32,
        score: if known == 0 { 0.0 } else { sum / known as f32 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Update;
    use cairn_core::occupancy::SensorModel;

    /// A room with walls near x = ±3, y = ±2 (on cell centres) and a pillar, mapped from the
    /// origin.
    fn room() -> (ProbabilityGrid, Vec<[f64; 2]>) {
        let mut pts = Vec::new();
        let (x0, x1, y0, y1) = (-2.975, 3.025, -1.975, 2.025);
        let mut t = x0;
        while t <= x1 {
            pts.push([t, y1]);
            pts.push([t, y0]);
            t += 0.02;
        }
        let mut t = y0;
        while t <= y1 {
            pts.push([x1, t]);
            pts.push([x0, t]);
            t += 0.02;
        }
        for k in 0..40 {
            let a = k as f64 * std::f64::consts::TAU / 40.0;
            pts.push([1.0 + 0.2 * a.cos(), 0.7 + 0.2 * a.sin()]);
        }
        let mut g = ProbabilityGrid::new(0.05);
        let u = Update::from(&SensorModel::default());
        for _ in 0..3 {
            g.insert([0.0, 0.0], &pts, &[], &u);
        }
        (g, pts)
    }

    fn field(grid: &ProbabilityGrid) -> Field {
        Field::new(grid, grid.bounds(), &Blur::new(0.05, grid.resolution()))
    }

    #[test]
    fn branch_and_bound_finds_the_true_pose_from_far_off() {
        let (grid, world) = room();
        let truth = Pose2::new(0.4, -0.3, 0.15);
        let robot: Vec<[f64; 2]> = world
            .iter()
            .step_by(3)
            .map(|&p| transform(crate::se2::inverse(truth), p))
            .collect();
        let field = field(&grid);
        let stack = MaxStack::new(&field, 7);
        let window = Window {
            center: Pose2::new(0.0, 0.0, 0.0),
            linear: 0.8,
            angular: 0.3,
        };
        let m = search(&stack, &robot, window, angular_step(0.05, 4.0), 0.5).expect("a match");
        assert!(m.pose.distance(&truth) < 0.08, "{:?}", m.pose);
        assert!(
            wrap_angle(m.pose.yaw - truth.yaw).abs() < 0.03,
            "{:?}",
            m.pose
        );
        let refined = refine(
            &field,
            &robot,
            m.pose,
            m.pose,
            &Refine {
                iterations: 20,
                translation_weight: 0.0,
                rotation_weight: 0.0,
            },
        );
        assert!(
            refined.matched.pose.distance(&truth) < 0.03,
            "{:?}",
            refined.matched.pose
        );
        assert!(refined.matched.score >= m.score - 0.05);
        let f = fit(&grid, &field, &robot, refined.matched.pose);
        assert!(f.overlap > 0.95 && f.score > 0.6, "{f:?}");
        // The region a search needs holds every point of every candidate.
        let b = region(&robot, &window, 0.05, 0);
        for p in &robot {
            for pose in [
                truth,
                Pose2::new(0.8, 0.8, 0.3),
                Pose2::new(-0.8, -0.8, -0.3),
            ] {
                let c = grid.cell_of(transform(pose, *p));
                assert!(c[0] >= b.lo[0] && c[1] >= b.lo[1] && c[0] < b.hi[0] && c[1] < b.hi[1]);
            }
        }
    }

    #[test]
    fn branch_and_bound_equals_the_exhaustive_search() {
        let (grid, world) = room();
        let truth = Pose2::new(-0.2, 0.25, -0.1);
        let robot: Vec<[f64; 2]> = world
            .iter()
            .step_by(5)
            .map(|&p| transform(crate::se2::inverse(truth), p))
            .collect();
        let field = field(&grid);
        let stack = MaxStack::new(&field, 7);
        let flat = MaxStack::new(&field, 0);
        let window = Window {
            center: Pose2::new(0.0, 0.1, 0.0),
            linear: 0.4,
            angular: 0.15,
        };
        let step = angular_step(0.05, 4.0);
        let a = search(&stack, &robot, window, step, 0.0).expect("match");
        let b = search(&flat, &robot, window, step, 0.0).expect("match");
        assert_eq!(a.score, b.score);
    }

    #[test]
    fn pooling_is_the_maximum_over_each_block() {
        let (grid, _) = room();
        let f = field(&grid);
        let stack = MaxStack::new(&f, 3);
        let l0 = &stack.levels[0];
        for h in 1..=3usize {
            let l = &stack.levels[h];
            let side = 1i64 << h;
            for y in (l.lo[1]..l.lo[1] + l.size[1]).step_by(7) {
                for x in (l.lo[0]..l.lo[0] + l.size[0]).step_by(5) {
                    let mut m = 0;
                    for v in y..y + side {
                        for u in x..x + side {
                            m = m.max(l0.get(u, v));
                        }
                    }
                    assert_eq!(l.get(x, y), m, "level {h} at {x},{y}");
                }
            }
        }
    }

    #[test]
    fn nothing_reaches_a_score_above_what_the_map_allows() {
        let (grid, world) = room();
        let stack = MaxStack::new(&field(&grid), 7);
        let far: Vec<[f64; 2]> = world.iter().map(|p| [p[0] + 40.0, p[1]]).collect();
        let window = Window {
            center: Pose2::default(),
            linear: 0.3,
            angular: 0.05,
        };
        assert!(search(&stack, &far, window, 0.01, 0.3).is_none());
    }
}
