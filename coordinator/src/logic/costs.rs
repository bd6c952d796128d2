//! The robot × target table a round decides on: path costs (reported or estimated) and gains.

use cairn_core::fleet::{Bid, BidTarget, RobotId};

use super::index::{OwnReports, SearchScratch, TargetIndex};
use super::targets::MergedTarget;

/// What the coordinator does with a target a robot did not report.
///
/// Robots bid only their top K targets, and a robot's map may lag its peers' by a few deltas, so
/// a target is often missing from some robots' bids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnreportedCost {
    /// Path cost of the robot's own reported target nearest to it, plus the straight-line distance
    /// between the two viewpoints: the cost of going there via a place the robot can reach. It
    /// is an estimate, not a bound (the straight leg may be blocked); a robot with no finite
    /// report gets +∞.
    #[default]
    ViaNearestOwn,
    /// +∞: only robots that reported a target may get it.
    Forbidden,
}

/// Path costs and gains for one round, rows = robots (sorted by id), columns = merged targets.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundTable {
    /// The robots, sorted by id.
    pub robots: Vec<RobotId>,
    /// Row-major `robots.len() × gains.len()` path costs, metres; +∞ = forbidden.
    pub path_cost: Vec<f64>,
    /// Each target's information gain, bits.
    pub gains: Vec<f64>,
}

impl RoundTable {
    /// Number of targets (columns).
    pub fn cols(&self) -> usize {
        self.gains.len()
    }

    /// Path cost of row `i` to column `j`, metres.
    pub fn path(&self, i: usize, j: usize) -> f64 {
        self.path_cost[i * self.cols() + j]
    }
}

/// Builds the table for `bids` (sorted by robot) against `targets`.
///
/// Same as [`build_table_indexed`] with an index built here.
pub fn build_table(
    bids: &[&Bid],
    targets: &[MergedTarget],
    unreported: UnreportedCost,
) -> RoundTable {
    build_table_indexed(bids, targets, &TargetIndex::new(targets), unreported)
}

/// Builds the table for `bids` (sorted by robot) against `targets`, with `index` built over
/// `targets` ([`TargetIndex::new`]).
///
/// Row `i`, column `j`: robot `i`'s reported path cost to target `j` if it reported it, else the
/// [`UnreportedCost`] estimate; NaN becomes +∞ and negative costs 0. For
/// [`UnreportedCost::ViaNearestOwn`] the nearest own report of each target is found with the
/// k-d tree (`index`), exactly as the scan over every own report finds it (see the index's
/// module docs): the table is bit-for-bit the one of the straightforward scan, which the
/// proptests below keep as the reference. The tree rather than the scan: see
/// `docs/tuning.md#nearest-own-search`.
pub fn build_table_indexed(
    bids: &[&Bid],
    targets: &[MergedTarget],
    index: &TargetIndex,
    unreported: UnreportedCost,
) -> RoundTable {
    build_table_reusing(bids, targets, index, unreported, Vec::new(), 1)
}

/// [`build_table_indexed`] into the storage of `path_cost` (e.g. the previous round's
/// [`RoundTable::path_cost`]), so a round does not allocate and fault in a fresh 4 MB table.
///
/// Tables of [`PARALLEL_CELLS`] cells or more are filled on up to `threads` threads (whole rows
/// each, so the result does not depend on the split or the count).
pub fn build_table_reusing(
    bids: &[&Bid],
    targets: &[MergedTarget],
    index: &TargetIndex,
    unreported: UnreportedCost,
    path_cost: Vec<f64>,
    threads: usize,
) -> RoundTable {
    let threads = table_threads(bids.len(), targets.len(), threads);
    build_table_on(bids, targets, index, unreported, path_cost, threads)
}

/// [`build_table_reusing`] on `threads` threads.
fn build_table_on(
    bids: &[&Bid],
    targets: &[MergedTarget],
    index: &TargetIndex,
    unreported: UnreportedCost,
    mut path_cost: Vec<f64>,
    threads: usize,
) -> RoundTable {
    let m = targets.len();
    assert_eq!(
        index.len(),
        m,
        "the index must be built over the same targets"
    );
    let reported = reported_pairs(targets);
    let rows = Rows {
        targets,
        index,
        unreported,
        reported: &reported,
    };
    let none: &mut Vec<u8> = &mut Vec::new();
    fill_rows_on(
        bids,
        (m, &mut path_cost, 0.0),
        (0, none, 0),
        threads,
        |_, b, out, _| rows.fill(b, out),
    );
    RoundTable {
        robots: bids.iter().map(|b| b.robot).collect(),
        path_cost,
        gains: gains(targets),
    }
}

/// Each target's gain as the table holds it, bits (negative gains are 0).
pub(super) fn gains(targets: &[MergedTarget]) -> Vec<f64> {
    targets
        .iter()
        .map(|t| t.information_gain.max(0.0))
        .collect()
}

/// Which targets each robot reported: `(robot, column)`, sorted, one entry per pair whose
/// report `MergedTarget::report_of` finds.
pub(super) fn reported_pairs(targets: &[MergedTarget]) -> Vec<(RobotId, u32)> {
    let mut reported: Vec<(RobotId, u32)> = Vec::with_capacity(targets.len());
    for (j, t) in targets.iter().enumerate() {
        for r in &t.reports {
            if t.report_of(r.robot).is_some() {
                reported.push((r.robot, j as u32));
            }
        }
    }
    reported.sort_unstable();
    reported.dedup();
    reported
}

/// The reports of `robot` as `(column, report)`, in column order, from `reported`
/// ([`reported_pairs`] of `targets`).
pub(super) fn reports_of<'a>(
    targets: &'a [MergedTarget],
    reported: &'a [(RobotId, u32)],
    robot: RobotId,
) -> impl Iterator<Item = (usize, &'a BidTarget)> + Clone + 'a {
    let lo = reported.partition_point(|&(r, _)| r < robot);
    let hi = reported.partition_point(|&(r, _)| r <= robot);
    reported[lo..hi].iter().filter_map(move |&(_, j)| {
        let j = j as usize;
        targets[j].report_of(robot).map(|r| (j, r))
    })
}

/// Sizes two row-major outputs to `bids.len()` rows (`(width, storage, initial value)` each; a
/// width may be 0), each block of rows set to its initial value by the thread that fills it,
/// then fills them with `fill(first row, bids, rows of a, rows of b)` on `threads` threads,
/// each its own block of whole rows, so the result is the same bit for bit whatever the split.
pub(super) fn fill_rows_on<A, B, F>(
    bids: &[&Bid],
    (wa, a, ia): (usize, &mut Vec<A>, A),
    (wb, b, ib): (usize, &mut Vec<B>, B),
    threads: usize,
    fill: F,
) where
    A: Copy + Send + Sync,
    B: Copy + Send + Sync,
    F: Fn(usize, &[&Bid], &mut [A], &mut [B]) + Sync,
{
    // Storage kept from the last round keeps its length; only growth is written here, the
    // rest is set in the threads below (a 100 × 5000 matrix is 4 MB).
    a.truncate(bids.len() * wa);
    a.resize(bids.len() * wa, ia);
    b.truncate(bids.len() * wb);
    b.resize(bids.len() * wb, ib);
    if wa == 0 && wb == 0 {
        return;
    }
    let fill = |first: usize, bs: &[&Bid], oa: &mut [A], ob: &mut [B]| {
        oa.fill(ia);
        ob.fill(ib);
        fill(first, bs, oa, ob);
    };
    if threads <= 1 || bids.len() <= 1 {
        fill(0, bids, a, b);
        return;
    }
    let per = bids.len().div_ceil(threads);
    let (ra, rb) = (
        row_blocks(a, wa, per, threads),
        row_blocks(b, wb, per, threads),
    );
    std::thread::scope(|s| {
        let mut blocks = bids.chunks(per).zip(ra).zip(rb).enumerate();
        let first = blocks.next();
        for (k, ((bs, oa), ob)) in blocks {
            let fill = &fill;
            s.spawn(move || fill(k * per, bs, oa, ob));
        }
        if let Some((_, ((bs, oa), ob))) = first {
            fill(0, bs, oa, ob);
        }
    });
}

/// `v` in blocks of `per` rows of `width`; a zero width gives `count` empty blocks.
fn row_blocks<T>(v: &mut [T], width: usize, per: usize, count: usize) -> Vec<&mut [T]> {
    if width == 0 {
        (0..count).map(|_| &mut [][..]).collect()
    } else {
        v.chunks_mut(per * width).collect()
    }
}

/// Tables with at least this many cells are filled on several threads; below it a thread
/// costs more than it saves. Chosen by measurement, see `docs/tuning.md#table-threads`.
pub const PARALLEL_CELLS: usize = 100_000;

/// Most threads a table is filled on.
const MAX_TABLE_THREADS: usize = 4;

/// Threads for a `rows × cols` table: one below [`PARALLEL_CELLS`], else up to `threads` (the
/// caller's budget; at most [`MAX_TABLE_THREADS`], at most one per row).
pub(super) fn table_threads(rows: usize, cols: usize, threads: usize) -> usize {
    if rows.saturating_mul(cols) < PARALLEL_CELLS {
        return 1;
    }
    threads.clamp(1, MAX_TABLE_THREADS).min(rows.max(1))
}

/// A path cost as the table holds it: NaN is +∞ and a negative cost is 0 (nonsense from a
/// sender; free travel rather than something that outweighs everything).
#[inline]
pub(super) fn sanitize(c: f64) -> f64 {
    if c.is_nan() {
        f64::INFINITY
    } else {
        c.max(0.0)
    }
}

/// What filling a row needs, shared by the threads.
struct Rows<'a> {
    targets: &'a [MergedTarget],
    index: &'a TargetIndex,
    unreported: UnreportedCost,
    /// `(robot, column)` of every report, sorted.
    reported: &'a [(RobotId, u32)],
}

impl Rows<'_> {
    /// Fills `out` (`bids.len()` rows of `targets.len()`) for `bids`.
    fn fill(&self, bids: &[&Bid], out: &mut [f64]) {
        let (targets, reported) = (self.targets, self.reported);
        let m = targets.len();
        let mut own = OwnReports::default();
        let mut scratch = SearchScratch::default();
        for (bid, row) in bids.iter().zip(out.chunks_exact_mut(m)) {
            let mine = reports_of(targets, reported, bid.robot);
            match self.unreported {
                UnreportedCost::Forbidden => row.fill(f64::INFINITY),
                UnreportedCost::ViaNearestOwn => {
                    // The robot's own finite reports, in target order (ties go to the first).
                    own.clear();
                    for (_, r) in mine.clone().filter(|(_, r)| r.path_cost.is_finite()) {
                        own.push(r.centroid, r.path_cost, r.viewpoint);
                    }
                    self.index
                        .fill_via_nearest_own(&own, targets, row, &mut scratch);
                }
            }
            for (j, r) in mine {
                row[j] = r.path_cost;
            }
            for c in row.iter_mut() {
                *c = sanitize(*c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::index::nearest_scan;
    use super::super::targets::{dist, merge_targets};
    use super::*;
    use cairn_core::fleet::BidTarget;
    use proptest::prelude::*;

    /// The index of the point `(xs[k], ys[k])` nearest to `q`, the first of equally near ones
    /// (`None` without points): the scan the table was first built with.
    fn nearest(xs: &[f64], ys: &[f64], d2: &mut [f64], q: [f64; 2]) -> Option<usize> {
        for ((d, x), y) in d2.iter_mut().zip(xs).zip(ys) {
            let (dx, dy) = (x - q[0], y - q[1]);
            *d = dx * dx + dy * dy;
        }
        let min = d2.iter().fold(f64::INFINITY, |m, v| m.min(*v));
        d2.iter().position(|&v| v == min)
    }

    /// The straightforward table: for every robot and every target it did not report, a scan
    /// over all its own reports. What [`build_table`] must equal bit for bit.
    fn reference_table(
        bids: &[&Bid],
        targets: &[MergedTarget],
        unreported: UnreportedCost,
    ) -> RoundTable {
        let mut path_cost = Vec::with_capacity(bids.len() * targets.len());
        for bid in bids {
            let own: Vec<&BidTarget> = targets
                .iter()
                .filter_map(|t| t.report_of(bid.robot))
                .filter(|t| t.path_cost.is_finite())
                .collect();
            let ox: Vec<f64> = own.iter().map(|r| r.centroid[0]).collect();
            let oy: Vec<f64> = own.iter().map(|r| r.centroid[1]).collect();
            let mut d2 = vec![0.0f64; own.len()];
            for t in targets {
                let c = match t.report_of(bid.robot) {
                    Some(r) => r.path_cost,
                    None => match unreported {
                        UnreportedCost::Forbidden => f64::INFINITY,
                        UnreportedCost::ViaNearestOwn => nearest(&ox, &oy, &mut d2, t.centroid)
                            .and_then(|k| own.get(k))
                            .map_or(f64::INFINITY, |r| {
                                r.path_cost + dist(r.viewpoint, t.viewpoint)
                            }),
                    },
                };
                path_cost.push(if c.is_nan() {
                    f64::INFINITY
                } else {
                    c.max(0.0)
                });
            }
        }
        RoundTable {
            robots: bids.iter().map(|b| b.robot).collect(),
            path_cost,
            gains: targets
                .iter()
                .map(|t| t.information_gain.max(0.0))
                .collect(),
        }
    }

    fn bits(t: &RoundTable) -> Vec<u64> {
        t.path_cost.iter().map(|c| c.to_bits()).collect()
    }

    /// Bids of `robots` robots: each reports a cluster of targets around its own spot (as the
    /// round bench does), some on a coarse lattice so that exact ties are common, with
    /// occasional infinite and negative path costs.
    fn bids_strategy() -> impl Strategy<Value = Vec<Bid>> {
        let report = (
            -40i32..40,
            -40i32..40,
            prop_oneof![Just(0.25f64), Just(1.0), Just(0.37)],
            prop_oneof![8 => 0.0f64..50.0, 1 => Just(f64::INFINITY), 1 => -3.0f64..0.0],
            -2i32..3,
        );
        let robot = (-60i32..60, -60i32..60, prop::collection::vec(report, 0..40));
        prop::collection::vec(robot, 1..9).prop_map(|robots| {
            robots
                .into_iter()
                .enumerate()
                .map(|(r, (rx, ry, reports))| Bid {
                    robot: RobotId(r as u32 * 3),
                    seen_round: 0,
                    stamp: 0.0,
                    position: [f64::from(rx), f64::from(ry)],
                    targets: reports
                        .into_iter()
                        .enumerate()
                        .map(|(k, (x, y, step, cost, v))| {
                            let c = [
                                f64::from(rx) + f64::from(x) * step,
                                f64::from(ry) + f64::from(y) * step,
                            ];
                            BidTarget {
                                local_id: k as u32,
                                centroid: c,
                                viewpoint: [c[0] + f64::from(v) * 0.3, c[1]],
                                size: 5,
                                information_gain: 10.0,
                                path_cost: cost,
                                utility: 0.0,
                            }
                        })
                        .collect(),
                })
                .collect()
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        #[test]
        fn nearest_is_the_first_nearest(
            pts in prop::collection::vec((-20i32..20, -20i32..20), 0..70),
            q in (-60i32..60, -60i32..60),
        ) {
            // Integer lattices make ties common; the first of them must win.
            let xs: Vec<f64> = pts.iter().map(|p| f64::from(p.0)).collect();
            let ys: Vec<f64> = pts.iter().map(|p| f64::from(p.1)).collect();
            let q = [f64::from(q.0) * 0.5, f64::from(q.1) * 0.5];
            let mut want = None;
            let mut best = f64::INFINITY;
            for k in 0..xs.len() {
                let d = (xs[k] - q[0]).powi(2) + (ys[k] - q[1]).powi(2);
                if d < best {
                    best = d;
                    want = Some(k);
                }
            }
            let mut d2 = vec![0.0; xs.len()];
            prop_assert_eq!(nearest(&xs, &ys, &mut d2, q), want);
            let mut own = OwnReports::default();
            for (x, y) in xs.iter().zip(&ys) {
                own.push([*x, *y], 1.0, [*x, *y]);
            }
            prop_assert_eq!(nearest_scan(&own, q), want);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn indexed_table_equals_the_scan(
            bids in bids_strategy(),
            radius in prop_oneof![Just(0.0f64), Just(0.5), Just(1.0), Just(3.0)],
        ) {
            let targets = merge_targets(&bids, radius, usize::MAX);
            let refs: Vec<&Bid> = bids.iter().collect();
            for mode in [UnreportedCost::ViaNearestOwn, UnreportedCost::Forbidden] {
                let got = build_table(&refs, &targets, mode);
                let want = reference_table(&refs, &targets, mode);
                prop_assert_eq!(&got.robots, &want.robots);
                prop_assert_eq!(bits(&got), bits(&want));
                prop_assert_eq!(&got.gains, &want.gains);
            }
        }

        #[test]
        fn indexed_table_equals_the_scan_at_extreme_scales(
            bids in bids_strategy(),
            scale in prop_oneof![Just(1e-160f64), Just(1e-300), Just(1e150), Just(1e160)],
        ) {
            // Squared distances underflow to subnormals or overflow to +inf here.
            let mut bids = bids;
            for b in &mut bids {
                for t in &mut b.targets {
                    for v in t.centroid.iter_mut().chain(t.viewpoint.iter_mut()) {
                        *v *= scale;
                    }
                }
            }
            let targets = merge_targets(&bids, 0.0, usize::MAX);
            let refs: Vec<&Bid> = bids.iter().collect();
            let got = build_table(&refs, &targets, UnreportedCost::ViaNearestOwn);
            let want = reference_table(&refs, &targets, UnreportedCost::ViaNearestOwn);
            prop_assert_eq!(bits(&got), bits(&want));
        }
    }

    #[test]
    fn a_table_filled_on_several_threads_equals_the_scan() {
        // 45 robots × 60 reports, every report its own target: 121 500 cells, above
        // PARALLEL_CELLS, so the default build splits it whenever the machine has two cores.
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let bids: Vec<Bid> = (0..45u32)
            .map(|r| {
                let (rx, ry) = (f64::from(r % 9) * 12.0, f64::from(r / 9) * 12.0);
                Bid {
                    robot: RobotId(r),
                    seen_round: 0,
                    stamp: 0.0,
                    position: [rx, ry],
                    targets: (0..60)
                        .map(|k| {
                            let c = [rx + 20.0 * next() - 10.0, ry + 20.0 * next() - 10.0];
                            let cost = if k % 17 == 0 {
                                f64::INFINITY
                            } else {
                                30.0 * next()
                            };
                            t(k, c, cost)
                        })
                        .collect(),
                }
            })
            .collect();
        let refs: Vec<&Bid> = bids.iter().collect();
        let targets = merge_targets(&bids, 0.0, usize::MAX);
        assert!(refs.len() * targets.len() >= PARALLEL_CELLS);
        let index = TargetIndex::new(&targets);
        let want = reference_table(&refs, &targets, UnreportedCost::ViaNearestOwn);
        for threads in [1, 2, 3, 45, 60] {
            let got = build_table_on(
                &refs,
                &targets,
                &index,
                UnreportedCost::ViaNearestOwn,
                Vec::new(),
                threads,
            );
            assert_eq!(bits(&got), bits(&want), "{threads} threads");
        }
        let got = build_table(&refs, &targets, UnreportedCost::ViaNearestOwn);
        assert_eq!(bits(&got), bits(&want));
    }

    #[test]
    fn non_finite_centroids_are_estimated_as_the_scan_does() {
        // Merged targets built by hand: one centroid overflowed to +inf, one is NaN.
        let mk = |robot: u32, c: [f64; 2], cost: f64| MergedTarget {
            id: 0,
            anchor: c,
            centroid: c,
            viewpoint: [1.0, 2.0],
            information_gain: 1.0,
            size: 1,
            reports: vec![super::super::targets::Report {
                robot: RobotId(robot),
                target: t(0, c, cost),
            }],
        };
        let targets = vec![
            mk(0, [0.0, 0.0], 1.0),
            mk(0, [5.0, 0.0], 2.0),
            mk(1, [f64::INFINITY, 0.0], 1.0),
            mk(1, [f64::NAN, 0.0], 1.0),
            mk(1, [3.0, 1.0], 1.0),
        ];
        let b0 = Bid {
            robot: RobotId(0),
            seen_round: 0,
            stamp: 0.0,
            position: [0.0, 0.0],
            targets: Vec::new(),
        };
        let b1 = Bid {
            robot: RobotId(1),
            ..b0.clone()
        };
        let got = build_table(&[&b0, &b1], &targets, UnreportedCost::ViaNearestOwn);
        let want = reference_table(&[&b0, &b1], &targets, UnreportedCost::ViaNearestOwn);
        assert_eq!(bits(&got), bits(&want));
    }

    fn t(local_id: u32, c: [f64; 2], cost: f64) -> BidTarget {
        BidTarget {
            local_id,
            centroid: c,
            viewpoint: c,
            size: 5,
            information_gain: 10.0,
            path_cost: cost,
            utility: 10.0 - cost,
        }
    }

    #[test]
    fn unreported_targets_are_estimated_or_forbidden() {
        let a = Bid {
            robot: RobotId(0),
            seen_round: 0,
            stamp: 0.0,
            position: [0.0, 0.0],
            targets: vec![t(0, [1.0, 0.0], 1.0)],
        };
        let b = Bid {
            robot: RobotId(1),
            seen_round: 0,
            stamp: 0.0,
            position: [0.0, 0.0],
            targets: vec![t(0, [4.0, 0.0], 2.0)],
        };
        let targets = merge_targets([&a, &b], 0.5, 10);
        let table = build_table(&[&a, &b], &targets, UnreportedCost::ViaNearestOwn);
        assert_eq!(table.path(0, 0), 1.0);
        assert_eq!(table.path(0, 1), 1.0 + 3.0);
        assert_eq!(table.path(1, 0), 2.0 + 3.0);
        let table = build_table(&[&a, &b], &targets, UnreportedCost::Forbidden);
        assert_eq!(table.path(0, 1), f64::INFINITY);
        assert_eq!(table.path(1, 1), 2.0);
    }
}
