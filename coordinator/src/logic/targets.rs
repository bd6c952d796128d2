//! Merging the robots' frontier reports into one deduplicated target set.
//!
//! Two robots that share a map see the same frontier, each with its own local id and a slightly
//! different centroid. The coordinator must treat them as one target, or the assignment would send
//! both robots to the same place believing they go to different ones.
//!
//! Rule (deterministic, independent of bid arrival order): reports are visited sorted by
//! `(robot, local_id)`. Each report joins the nearest existing cluster whose *anchor* (the centroid
//! of the cluster's first report) lies within the merge radius and that holds no report of the same
//! robot yet; otherwise it founds a new cluster. A robot's own targets are never merged with each
//! other: the robot already split them on purpose (large frontiers are chopped into pieces), and
//! keeping one report per robot per cluster makes "robot i's cost to cluster j" well defined.
//! Anchors instead of running centroids keep the rule simple to reason about (no drift that could
//! let a cluster creep towards reports far from its origin).
//!
//! A report with an infinite path cost is a refusal: the robot gave that target up (unreachable
//! on its map, stalled on, visited for nothing, or found explored). It rules the target out for
//! that robot, but it is no target by itself: a cluster of refusals only is dropped (kept, it
//! would be a target of no gain at an estimated cost for every other robot; see
//! `docs/tuning.md#refusals`).

use cairn_core::fleet::{Bid, BidTarget, RobotId};

/// One report of a target by one robot, as kept inside a cluster.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Who reported it.
    pub robot: RobotId,
    /// The robot's report.
    pub target: BidTarget,
}

/// One deduplicated target: the reports of the same frontier by different robots.
#[derive(Debug, Clone, PartialEq)]
pub struct MergedTarget {
    /// Index in the merged set (also the coordinator-wide target id of the round).
    pub id: u32,
    /// The founding report's centroid, world metres.
    pub anchor: [f64; 2],
    /// Mean of the members' centroids, world metres (what the assignment publishes).
    pub centroid: [f64; 2],
    /// The viewpoint of the member with the largest information gain (ties: first member).
    pub viewpoint: [f64; 2],
    /// Largest information gain any member reported, bits. Robots compute IG on their own merged
    /// maps; the largest value is the least-explored view, and it is the same for every robot so
    /// the gain term cannot favour one robot over another for the same target.
    pub information_gain: f64,
    /// Largest frontier size any member reported, cells.
    pub size: u32,
    /// Members sorted by robot id; at most one per robot.
    pub reports: Vec<Report>,
}

impl MergedTarget {
    /// The report of `robot`, if it reported this target.
    pub fn report_of(&self, robot: RobotId) -> Option<&BidTarget> {
        self.reports
            .binary_search_by_key(&robot, |r| r.robot)
            .ok()
            .map(|i| &self.reports[i].target)
    }
}

/// Euclidean distance between two points, metres. A plain square root, not `hypot`: inputs
/// are validated coordinates (|x| <= 1e6), so nothing overflows; chosen by measurement, see
/// `docs/tuning.md#distance-without-hypot`.
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    (dx * dx + dy * dy).sqrt()
}

/// `floor(x)` clamped to `0..n` (NaN to 0): truncation after clamping to `[0, n]` is the same
/// and needs no libm call (`floor` is one on baseline x86-64, and this runs per report).
#[inline]
pub(crate) fn cell_index(x: f64, n: i64) -> i64 {
    (x.max(0.0).min(n as f64) as i64).min(n - 1)
}

/// Seeds (anchors, group founders) in a dense grid over the extent of the points that may
/// become seeds, for "nearest seed within the radius" while seeds are still being added: cells
/// of at least the radius (a hair more, so the 3 × 3 cells around a point hold every seed
/// within the radius whatever the rounding), enlarged if that would make more than about twice
/// as many cells as points; each cell keeps its seeds as a linked list. Chosen over hash-map
/// buckets by measurement, see `docs/tuning.md#seed-grid`.
pub(crate) struct SeedGrid {
    lo: [f64; 2],
    cell: f64,
    nx: i64,
    ny: i64,
    head: Vec<u32>,
    next: Vec<u32>,
    seeds: Vec<[f64; 2]>,
}

impl SeedGrid {
    const NONE: u32 = u32::MAX;

    /// A grid for `points` (finite) and `radius`.
    pub(crate) fn new(points: impl Iterator<Item = [f64; 2]>, radius: f64) -> Self {
        let (mut lo, mut hi, mut n) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2], 0usize);
        for p in points {
            for a in 0..2 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
            n += 1;
        }
        let m = n.max(1) as f64;
        let (w, h) = ((hi[0] - lo[0]).max(0.0), (hi[1] - lo[1]).max(0.0));
        let cell = (radius * (1.0 + 1e-9))
            .max((w * h / (2.0 * m)).sqrt())
            .max(w.max(h) / (2.0 * m))
            .max(1e-9);
        // Non-finite extents (no points) give one cell.
        let count = |e: f64| {
            if e.is_finite() {
                (e / cell).floor() as i64 + 1
            } else {
                1
            }
        };
        let (nx, ny) = (count(w), count(h));
        Self {
            lo: if lo[0].is_finite() && lo[1].is_finite() {
                lo
            } else {
                [0.0; 2]
            },
            cell,
            nx,
            ny,
            head: vec![Self::NONE; (nx * ny) as usize],
            next: Vec::new(),
            seeds: Vec::new(),
        }
    }

    fn key(&self, p: [f64; 2]) -> (i64, i64) {
        let k = |a: usize, n: i64| cell_index((p[a] - self.lo[a]) / self.cell, n);
        (k(0, self.nx), k(1, self.ny))
    }

    /// Calls `f(seed, distance)` for every seed within `radius` of `p` (by [`dist`]; `radius`
    /// no more than the grid was made for), in a fixed order.
    pub(crate) fn within(&self, p: [f64; 2], radius: f64, mut f: impl FnMut(u32, f64)) {
        let (kx, ky) = self.key(p);
        for iy in (ky - 1).max(0)..=(ky + 1).min(self.ny - 1) {
            for ix in (kx - 1).max(0)..=(kx + 1).min(self.nx - 1) {
                let mut g = self.head[(iy * self.nx + ix) as usize];
                while g != Self::NONE {
                    let d = dist(self.seeds[g as usize], p);
                    if d <= radius {
                        f(g, d);
                    }
                    g = self.next[g as usize];
                }
            }
        }
    }

    /// The nearest seed to `p` within `radius` (by [`dist`]; ties to the older seed) that
    /// `accept` takes.
    fn nearest(&self, p: [f64; 2], radius: f64, accept: impl Fn(u32) -> bool) -> Option<u32> {
        let mut best: Option<(f64, u32)> = None;
        self.within(p, radius, |g, d| {
            if best.is_none_or(|(bd, bg)| d < bd || (d == bd && g < bg)) && accept(g) {
                best = Some((d, g));
            }
        });
        best.map(|(_, g)| g)
    }

    /// Adds a seed at `p` (one of the points the grid was made for); returns its index.
    pub(crate) fn push(&mut self, p: [f64; 2]) -> u32 {
        let (kx, ky) = self.key(p);
        let at = (ky * self.nx + kx) as usize;
        let g = self.seeds.len() as u32;
        self.next.push(self.head[at]);
        self.head[at] = g;
        self.seeds.push(p);
        g
    }
}

/// For each of `points`, the target whose centroid is nearest to it within `radius` (distance
/// as [`dist`] computes it; ties to the lower index), as a scan over every target finds it;
/// `None` for a point that is `None` or has no target in reach.
pub fn nearest_targets_within(
    targets: &[MergedTarget],
    points: impl IntoIterator<Item = Option<[f64; 2]>>,
    radius: f64,
) -> Vec<Option<usize>> {
    let mut grid = SeedGrid::new(targets.iter().map(|t| t.centroid), radius);
    for t in targets {
        grid.push(t.centroid);
    }
    points
        .into_iter()
        .map(|p| {
            p.and_then(|p| grid.nearest(p, radius, |_| true))
                .map(|j| j as usize)
        })
        .collect()
}

/// Merges the targets of `bids` (any order) into clusters; see the module docs for the rule.
///
/// Targets with non-finite coordinates or gain are skipped (the wire layer validates, but the
/// coordinator must not be steered by a NaN either way). `max_targets` caps the result to the
/// clusters of largest information gain (ties by id) so a flood of reports cannot blow up the
/// matrix; ids are then renumbered densely in anchor order.
pub fn merge_targets<'a>(
    bids: impl IntoIterator<Item = &'a Bid>,
    merge_radius: f64,
    max_targets: usize,
) -> Vec<MergedTarget> {
    let mut reports: Vec<Report> = bids
        .into_iter()
        .flat_map(|b| {
            b.targets.iter().map(move |t| Report {
                robot: b.robot,
                target: t.clone(),
            })
        })
        .filter(|r| {
            let t = &r.target;
            t.centroid
                .iter()
                .chain(t.viewpoint.iter())
                .all(|v| v.is_finite())
                && t.information_gain.is_finite()
                && !t.path_cost.is_nan()
        })
        .collect();
    reports.sort_by_key(|r| (r.robot, r.target.local_id));
    // Duplicate local ids within one robot's bid are a sender bug; keep the first.
    reports.dedup_by(|b, a| a.robot == b.robot && a.target.local_id == b.target.local_id);

    // Reports come robot by robot, so a cluster holds a report of the current robot exactly
    // when its latest member is that robot's.
    let mut grid = SeedGrid::new(reports.iter().map(|r| r.target.centroid), merge_radius);
    let mut last: Vec<RobotId> = Vec::new();
    let mut cluster_of: Vec<u32> = Vec::with_capacity(reports.len());
    for report in &reports {
        let (c, robot) = (report.target.centroid, report.robot);
        let k = match grid.nearest(c, merge_radius, |k| last[k as usize] != robot) {
            Some(k) => k,
            None => {
                last.push(robot);
                grid.push(c)
            }
        };
        last[k as usize] = robot;
        cluster_of.push(k);
    }
    let mut sizes = vec![0usize; grid.seeds.len()];
    for &k in &cluster_of {
        sizes[k as usize] += 1;
    }
    let mut members: Vec<Vec<Report>> = sizes.iter().map(|&n| Vec::with_capacity(n)).collect();
    // In report order, so each cluster's members are sorted by robot.
    for (report, &k) in reports.into_iter().zip(&cluster_of) {
        members[k as usize].push(report);
    }
    let mut merged: Vec<MergedTarget> = grid
        .seeds
        .iter()
        .zip(members)
        .map(|(&anchor, reports)| {
            let n = reports.len() as f64;
            let centroid = [
                reports.iter().map(|r| r.target.centroid[0]).sum::<f64>() / n,
                reports.iter().map(|r| r.target.centroid[1]).sum::<f64>() / n,
            ];
            let mut best = &reports[0].target;
            for r in &reports[1..] {
                if r.target.information_gain > best.information_gain {
                    best = &r.target;
                }
            }
            MergedTarget {
                id: 0,
                anchor,
                centroid,
                viewpoint: best.viewpoint,
                information_gain: best.information_gain,
                size: reports.iter().map(|r| r.target.size).max().unwrap_or(0),
                reports,
            }
        })
        .filter(|m| m.reports.iter().any(|r| r.target.path_cost.is_finite()))
        .collect();
    if merged.len() > max_targets {
        let order = by_gain(&merged);
        let mut keep = vec![false; merged.len()];
        for &i in order.iter().take(max_targets) {
            keep[i] = true;
        }
        let mut k = keep.iter();
        merged.retain(|_| *k.next().unwrap_or(&false));
    }
    for (i, m) in merged.iter_mut().enumerate() {
        m.id = i as u32;
    }
    merged
}

/// Indices of `targets` by decreasing information gain, ties by index.
pub(crate) fn by_gain(targets: &[MergedTarget]) -> Vec<usize> {
    // Sorted as (gain, index) pairs rather than indices looked up in the targets: a total
    // order, so the unstable sort is deterministic, and the comparisons stay in cache.
    let mut keyed: Vec<(f64, usize)> = targets
        .iter()
        .enumerate()
        .map(|(j, t)| (t.information_gain, j))
        .collect();
    keyed.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    keyed.into_iter().map(|(_, j)| j).collect()
}

/// Groups targets that would show a robot much the same cells: the pieces of one large
/// frontier (robots chop them up, and the merge keeps a robot's own pieces apart) and frontiers
/// within a few metres of each other. The Hungarian strategy sends at most one robot to each
/// group (when robots outnumber groups, the spare ones go to the groups' other targets first),
/// which is what Burgard's discount of targets near chosen ones achieves greedily; a linear
/// assignment cannot discount, but it can exclude.
///
/// Rule (deterministic): targets are visited by decreasing gain (ties by id); each joins the
/// group whose founding target's centroid is nearest within `radius` (ties to the older group),
/// else founds a group. Returns each target's group and the number of groups; groups are
/// numbered in founding order. `radius` 0 (or not finite and positive) gives every target its
/// own group.
pub fn exclusion_groups(targets: &[MergedTarget], radius: f64) -> (Vec<u32>, usize) {
    if !(radius.is_finite() && radius > 0.0) {
        return ((0..targets.len() as u32).collect(), targets.len());
    }
    let mut grid = SeedGrid::new(targets.iter().map(|t| t.centroid), radius);
    let mut group = vec![0u32; targets.len()];
    for j in by_gain(targets) {
        let c = targets[j].centroid;
        group[j] = match grid.nearest(c, radius, |_| true) {
            Some(g) => g,
            None => grid.push(c),
        };
    }
    (group, grid.seeds.len())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A cluster as (anchor, sorted (robot, local id) members).
    type Cluster = ([f64; 2], Vec<(RobotId, u32)>);

    /// The clustering rule as a scan over every cluster (what the bucketed version must equal).
    fn reference_anchors(bids: &[Bid], merge_radius: f64) -> Vec<Cluster> {
        let mut reports: Vec<(RobotId, &BidTarget)> = bids
            .iter()
            .flat_map(|b| b.targets.iter().map(move |t| (b.robot, t)))
            .collect();
        reports.sort_by_key(|(r, t)| (*r, t.local_id));
        reports.dedup_by(|b, a| a.0 == b.0 && a.1.local_id == b.1.local_id);
        let mut clusters: Vec<Cluster> = Vec::new();
        for (robot, t) in reports {
            let mut best: Option<(f64, usize)> = None;
            for (i, (anchor, members)) in clusters.iter().enumerate() {
                let d = dist(*anchor, t.centroid);
                if d <= merge_radius
                    && !members.iter().any(|m| m.0 == robot)
                    && best.is_none_or(|(bd, _)| d < bd)
                {
                    best = Some((d, i));
                }
            }
            match best {
                Some((_, i)) => clusters[i].1.push((robot, t.local_id)),
                None => clusters.push((t.centroid, vec![(robot, t.local_id)])),
            }
        }
        for c in &mut clusters {
            c.1.sort();
        }
        clusters
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn bucketed_merge_equals_the_full_scan(
            pts in prop::collection::vec((0u32..6, -30i32..30, -30i32..30), 0..120),
            radius in prop_oneof![Just(0.0f64), Just(0.5), Just(1.0), Just(2.5)],
        ) {
            let mut bids: Vec<Bid> = (0..6u32)
                .map(|r| Bid {
                    robot: RobotId(r),
                    seen_round: 0,
                    stamp: 0.0,
                    position: [0.0, 0.0],
                    targets: Vec::new(),
                })
                .collect();
            for (k, &(r, x, y)) in pts.iter().enumerate() {
                // Half-metre lattice: exact ties and points exactly at the radius are common.
                let c = [f64::from(x) * 0.5, f64::from(y) * 0.5];
                bids[r as usize].targets.push(target(k as u32, c, 10.0, 1.0));
            }
            let merged = merge_targets(&bids, radius, usize::MAX);
            let mut got: Vec<Cluster> = merged
                .iter()
                .map(|m| {
                    let mut v: Vec<(RobotId, u32)> =
                        m.reports.iter().map(|r| (r.robot, r.target.local_id)).collect();
                    v.sort();
                    (m.anchor, v)
                })
                .collect();
            let mut want = reference_anchors(&bids, radius);
            let order = |a: &Cluster, b: &Cluster| a.1.cmp(&b.1);
            got.sort_by(order);
            want.sort_by(order);
            prop_assert_eq!(got, want);
        }
    }

    /// The grouping rule as a scan over every group.
    fn reference_groups(targets: &[MergedTarget], radius: f64) -> Vec<u32> {
        let mut seeds: Vec<[f64; 2]> = Vec::new();
        let mut group = vec![0; targets.len()];
        for j in by_gain(targets) {
            let c = targets[j].centroid;
            let mut best: Option<(f64, usize)> = None;
            for (g, s) in seeds.iter().enumerate() {
                let d = dist(*s, c);
                if d <= radius && best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, g));
                }
            }
            group[j] = match best {
                Some((_, g)) => g as u32,
                None => {
                    seeds.push(c);
                    (seeds.len() - 1) as u32
                }
            };
        }
        group
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn bucketed_groups_equal_the_full_scan(
            pts in prop::collection::vec((-30i32..30, -30i32..30, 0u8..4), 0..150),
            radius in prop_oneof![Just(0.5f64), Just(1.0), Just(2.5), Just(7.0)],
        ) {
            // Half-metre lattice and four gain levels: exact ties in distance and gain abound.
            let targets: Vec<BidTarget> = pts
                .iter()
                .enumerate()
                .map(|(k, &(x, y, g))| {
                    let c = [f64::from(x) * 0.5, f64::from(y) * 0.5];
                    target(k as u32, c, f64::from(g) * 10.0, 1.0)
                })
                .collect();
            let merged = merge_targets(&[bid(0, targets)], 0.0, usize::MAX);
            let (got, n) = exclusion_groups(&merged, radius);
            let want = reference_groups(&merged, radius);
            prop_assert_eq!(n, want.iter().map(|&g| g + 1).max().unwrap_or(0) as usize);
            prop_assert_eq!(got, want);
        }
    }

    #[test]
    fn pieces_of_one_frontier_form_one_group_and_far_ones_their_own() {
        let merged = merge_targets(
            &[bid(
                0,
                vec![
                    target(0, [0.0, 0.0], 50.0, 1.0),
                    target(1, [1.5, 0.0], 80.0, 1.0),
                    target(2, [3.0, 0.0], 60.0, 1.0),
                    target(3, [10.0, 0.0], 10.0, 1.0),
                ],
            )],
            1.0,
            usize::MAX,
        );
        assert_eq!(merged.len(), 4, "one robot's pieces are not merged");
        // Target 1 (most informative) founds group 0 and takes both neighbours within 2 m;
        // target 3 is 8.5 m away.
        assert_eq!(exclusion_groups(&merged, 2.0), (vec![0, 0, 0, 1], 2));
        assert_eq!(exclusion_groups(&merged, 0.0), (vec![0, 1, 2, 3], 4));
        assert_eq!(exclusion_groups(&merged, f64::NAN), (vec![0, 1, 2, 3], 4));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn nearest_targets_within_equal_the_scan(
            pts in prop::collection::vec((-30i32..30, -30i32..30), 0..200),
            odd in prop::collection::vec(0usize..200, 0..3),
            queries in prop::collection::vec((-70i32..70, -70i32..70), 1..8),
            radius in prop_oneof![Just(0.0f64), Just(0.5), Just(2.0), Just(7.5), Just(f64::INFINITY)],
        ) {
            // A quarter-metre lattice: exact ties and distances exactly at the radius are
            // common; a few non-finite centroids must neither panic nor be found in reach.
            let mut targets: Vec<MergedTarget> = merge_targets(
                &[bid(0, pts.iter().enumerate().map(|(k, &(x, y))| {
                    target(k as u32, [f64::from(x) * 0.25, f64::from(y) * 0.25], 1.0, 1.0)
                }).collect())],
                0.0,
                usize::MAX,
            );
            for (k, &i) in odd.iter().enumerate() {
                if let Some(t) = targets.get_mut(i) {
                    t.centroid = [[f64::INFINITY, 0.0], [f64::NAN, 1.0], [0.0, f64::NEG_INFINITY]][k];
                }
            }
            let points: Vec<[f64; 2]> = queries
                .iter()
                .map(|&(x, y)| [f64::from(x) * 0.25, f64::from(y) * 0.25])
                .collect();
            let got = nearest_targets_within(&targets, points.iter().map(|&p| Some(p)), radius);
            for (p, got) in points.iter().zip(got) {
                let want = targets
                    .iter()
                    .enumerate()
                    .map(|(j, t)| (dist(t.centroid, *p), j))
                    .filter(|(d, _)| *d <= radius)
                    .min_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(_, j)| j);
                prop_assert_eq!(got, want, "p {:?}", p);
            }
        }
    }

    #[test]
    fn no_targets_or_no_point_finds_nothing() {
        assert_eq!(
            nearest_targets_within(&[], [Some([0.0, 0.0])], 1.0),
            vec![None]
        );
        let t = merge_targets(&[bid(0, vec![target(0, [0.0, 0.0], 1.0, 1.0)])], 1.0, 9);
        assert_eq!(
            nearest_targets_within(&t, [None, Some([0.5, 0.0]), Some([3.0, 0.0])], 1.0),
            vec![None, Some(0), None]
        );
    }

    pub(crate) fn target(local_id: u32, c: [f64; 2], ig: f64, cost: f64) -> BidTarget {
        BidTarget {
            local_id,
            centroid: c,
            viewpoint: c,
            size: 10,
            information_gain: ig,
            path_cost: cost,
            utility: ig - cost,
        }
    }

    fn bid(robot: u32, targets: Vec<BidTarget>) -> Bid {
        Bid {
            robot: RobotId(robot),
            seen_round: 0,
            stamp: 0.0,
            position: [0.0, 0.0],
            targets,
        }
    }

    #[test]
    fn refusals_rule_a_robot_out_but_are_no_targets() {
        let refusal = |id, c| target(id, c, 0.0, f64::INFINITY);
        // Robot 0 refuses a target robot 1 reports, and one nobody reports.
        let a = bid(0, vec![refusal(1, [1.0, 1.0]), refusal(2, [9.0, 9.0])]);
        let b = bid(1, vec![target(7, [1.2, 0.9], 12.0, 5.0)]);
        let m = merge_targets([&a, &b], 0.5, 100);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].information_gain, 12.0);
        // The refusal stays the robot's report, so its cost there is infinite, not estimated.
        assert_eq!(
            m[0].report_of(RobotId(0)).map(|r| r.path_cost),
            Some(f64::INFINITY)
        );
        assert!(merge_targets([&a], 0.5, 100).is_empty());
    }

    #[test]
    fn same_frontier_from_two_robots_is_one_target() {
        let a = bid(0, vec![target(0, [1.0, 1.0], 10.0, 2.0)]);
        let b = bid(1, vec![target(7, [1.3, 0.9], 12.0, 5.0)]);
        let m = merge_targets([&a, &b], 0.5, 100);
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].reports.len(), 2);
        assert_eq!(m[0].information_gain, 12.0);
        assert!(m[0].report_of(RobotId(1)).is_some());
        assert!(m[0].report_of(RobotId(2)).is_none());
    }

    #[test]
    fn a_robots_own_targets_stay_apart() {
        let a = bid(
            0,
            vec![
                target(0, [1.0, 1.0], 10.0, 2.0),
                target(1, [1.2, 1.0], 10.0, 2.0),
            ],
        );
        assert_eq!(merge_targets([&a], 0.5, 100).len(), 2);
    }

    #[test]
    fn far_targets_stay_apart_and_order_does_not_matter() {
        let a = bid(
            0,
            vec![
                target(0, [1.0, 1.0], 10.0, 2.0),
                target(1, [5.0, 1.0], 3.0, 2.0),
            ],
        );
        let b = bid(1, vec![target(0, [5.2, 1.1], 4.0, 1.0)]);
        let m1 = merge_targets([&a, &b], 0.5, 100);
        let m2 = merge_targets([&b, &a], 0.5, 100);
        assert_eq!(m1, m2);
        assert_eq!(m1.len(), 2);
    }

    #[test]
    fn cap_keeps_the_largest_gains() {
        let a = bid(
            0,
            (0..5)
                .map(|i| target(i, [i as f64 * 10.0, 0.0], i as f64, 1.0))
                .collect(),
        );
        let m = merge_targets([&a], 0.5, 2);
        assert_eq!(m.len(), 2);
        assert_eq!(m[0].information_gain, 3.0);
        assert_eq!(m[1].information_gain, 4.0);
        assert_eq!((m[0].id, m[1].id), (0, 1));
    }

    #[test]
    fn nan_reports_are_skipped() {
        let a = bid(0, vec![target(0, [f64::NAN, 1.0], 10.0, 2.0)]);
        assert!(merge_targets([&a], 0.5, 100).is_empty());
    }
}
