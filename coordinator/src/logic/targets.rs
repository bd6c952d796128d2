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
/// are validated coordinates (|x| <= 1e6), so nothing overflows, and libm's `hypot` was most of a
/// 100-robot round's time.
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    (dx * dx + dy * dy).sqrt()
}

/// Hashing of grid cells for the merge's buckets: a multiply-rotate mix (as rustc's FxHash)
/// instead of the default SipHash (nine lookups per report). Only lookups use the
/// map (never its iteration order), so the hash cannot change a result; keys come from the
/// coordinator's own bucketing, so hash flooding is not a concern beyond what the target cap
/// already bounds.
#[derive(Debug, Clone, Copy, Default)]
struct CellHash;

impl std::hash::BuildHasher for CellHash {
    type Hasher = CellHasher;
    fn build_hasher(&self) -> CellHasher {
        CellHasher(0)
    }
}

#[derive(Debug)]
struct CellHasher(u64);

impl CellHasher {
    #[inline]
    fn add(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
}

impl std::hash::Hasher for CellHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.add(u64::from(b));
        }
    }
    fn write_i64(&mut self, v: i64) {
        self.add(v as u64);
    }
    fn finish(&self) -> u64 {
        // Fold the well-mixed high half into the low bits the table indexes by.
        self.0 ^ (self.0 >> 29)
    }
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

    // Anchors are bucketed in cells of twice the merge radius, so the anchors within reach of
    // a report are in the 2 × 2 block of cells nearest to it (four lookups, not nine); candidates
    // are tried in cluster order, which keeps the rule (nearest anchor, ties to the older
    // cluster) of a scan over every cluster.
    let cell = 2.0 * merge_radius.max(1e-3);
    let key = |p: [f64; 2]| ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
    // The block's cells along one axis: the point's cell and the one on the side of the half
    // it lies in; both neighbours within a hair of the middle, so an anchor whose computed
    // distance rounds to the radius is never missed.
    let block = |v: f64| {
        let u = v / cell;
        let k = u.floor();
        let f = u - k;
        let (lo, hi) = if f < 0.5 - 1e-6 {
            (k - 1.0, k)
        } else if f > 0.5 + 1e-6 {
            (k, k + 1.0)
        } else {
            (k - 1.0, k + 1.0)
        };
        (lo as i64, hi as i64)
    };
    let mut buckets: std::collections::HashMap<(i64, i64), Vec<usize>, CellHash> =
        std::collections::HashMap::with_capacity_and_hasher(reports.len(), CellHash);
    let mut clusters: Vec<([f64; 2], Vec<Report>)> = Vec::new();
    let mut candidates: Vec<usize> = Vec::new();
    for report in reports {
        let c = report.target.centroid;
        let (kx, ky) = key(c);
        let ((x0, x1), (y0, y1)) = (block(c[0]), block(c[1]));
        candidates.clear();
        // Keys of huge coordinates saturate (`as i64`, also for the block's ends); a cell seen
        // twice is deduplicated below.
        for x in x0..=x1 {
            for y in y0..=y1 {
                if let Some(v) = buckets.get(&(x, y)) {
                    candidates.extend_from_slice(v);
                }
            }
        }
        candidates.sort_unstable();
        candidates.dedup();
        let mut best: Option<(f64, usize)> = None;
        for &i in &candidates {
            let (anchor, members) = &clusters[i];
            let d = dist(*anchor, c);
            if d <= merge_radius
                && !members.iter().any(|m| m.robot == report.robot)
                && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, i));
            }
        }
        match best {
            Some((_, i)) => clusters[i].1.push(report),
            None => {
                buckets.entry((kx, ky)).or_default().push(clusters.len());
                clusters.push((c, vec![report]));
            }
        }
    }

    let mut merged: Vec<MergedTarget> = clusters
        .into_iter()
        .map(|(anchor, mut reports)| {
            reports.sort_by_key(|r| r.robot);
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
    let mut order: Vec<usize> = (0..targets.len()).collect();
    order.sort_by(|&a, &b| {
        targets[b]
            .information_gain
            .total_cmp(&targets[a].information_gain)
            .then(a.cmp(&b))
    });
    order
}

/// Groups targets that would show a robot much the same cells: the pieces of one large
/// frontier (robots chop them up, and the merge keeps a robot's own pieces apart) and frontiers
/// within a few metres of each other. The Hungarian strategy sends at most one robot to each
/// group (more only when robots outnumber groups), which is what Burgard's discount of targets
/// near chosen ones achieves greedily; a linear assignment cannot discount, but it can exclude.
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
    let order = by_gain(targets);
    let key = |p: [f64; 2]| {
        (
            (p[0] / radius).floor() as i64,
            (p[1] / radius).floor() as i64,
        )
    };
    let mut buckets: std::collections::HashMap<(i64, i64), Vec<u32>, CellHash> =
        std::collections::HashMap::with_capacity_and_hasher(targets.len(), CellHash);
    let mut seeds: Vec<[f64; 2]> = Vec::new();
    let mut group = vec![0u32; targets.len()];
    for j in order {
        let c = targets[j].centroid;
        let (kx, ky) = key(c);
        let mut best: Option<(f64, u32)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                let cell = (kx.saturating_add(dx), ky.saturating_add(dy));
                for &g in buckets.get(&cell).map_or(&[][..], |v| v.as_slice()) {
                    let d = dist(seeds[g as usize], c);
                    if d <= radius && best.is_none_or(|(bd, bg)| d < bd || (d == bd && g < bg)) {
                        best = Some((d, g));
                    }
                }
            }
        }
        group[j] = match best {
            Some((_, g)) => g,
            None => {
                let g = seeds.len() as u32;
                buckets.entry((kx, ky)).or_default().push(g);
                seeds.push(c);
                g
            }
        };
    }
    (group, seeds.len())
}

#[cfg(test)]
mod tests {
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
