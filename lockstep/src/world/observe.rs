//! Which world cells each robot's laser has seen, and when: the raw material of the coverage,
//! overlap and t50/t90/t99 metrics.

use cairn_core::Grid;

/// Whether cell `index` is set in a robot's seen bits (cell `i` is bit `i % 64` of word
/// `i / 64`); false beyond them.
#[inline]
pub(crate) fn is_set(bits: &[u64], index: usize) -> bool {
    bits.get(index / 64)
        .is_some_and(|w| w >> (index % 64) & 1 == 1)
}

/// Per-robot bitsets over the world's cells, plus per cell the number of robots that have seen it
/// and the simulated time it was first seen.
#[derive(Debug, Clone)]
pub struct Observations {
    cells: usize,
    words: usize,
    bits: Vec<u64>,
    observers: Vec<u16>,
    first_seen: Vec<f64>,
    /// Per robot, the cells it was the first robot to see.
    discovered: Vec<u64>,
}

impl Observations {
    pub(crate) fn new(robots: usize, cells: usize) -> Self {
        let words = cells.div_ceil(64);
        Self {
            cells,
            words,
            bits: vec![0; words * robots],
            observers: vec![0; cells],
            first_seen: vec![f64::INFINITY; cells],
            discovered: vec![0; robots],
        }
    }

    /// Records that `robot` saw cell `index` at `time` (seconds).
    #[inline]
    pub(crate) fn mark(&mut self, robot: usize, index: usize, time: f64) {
        let w = robot * self.words + index / 64;
        let m = 1u64 << (index % 64);
        if self.bits[w] & m == 0 {
            self.bits[w] |= m;
            let n = &mut self.observers[index];
            if *n == 0 {
                self.first_seen[index] = time;
                self.discovered[robot] += 1;
            }
            *n = n.saturating_add(1);
        }
    }

    /// `robot`'s seen bits, for [`is_set`] (empty for an unknown robot).
    pub(crate) fn seen_bits(&self, robot: usize) -> &[u64] {
        self.bits
            .get(robot * self.words..(robot + 1) * self.words)
            .unwrap_or(&[])
    }

    /// Whether `robot` has seen cell `index` (row-major). False for indices out of range.
    pub fn seen_by(&self, robot: usize, index: usize) -> bool {
        index < self.cells && is_set(self.seen_bits(robot), index)
    }

    /// How many cells `robot` was the first robot to see (0 for an unknown robot).
    pub fn discovered(&self, robot: usize) -> u64 {
        self.discovered.get(robot).copied().unwrap_or(0)
    }

    /// Per cell (row-major), how many robots have seen it.
    pub fn observers(&self) -> &[u16] {
        &self.observers
    }

    /// Per cell (row-major), the simulated time it was first seen by any robot, seconds
    /// (`f64::INFINITY` if never).
    pub fn first_seen(&self) -> &[f64] {
        &self.first_seen
    }
}

/// Coverage figures of the cells marked `true` in a reachable-cells mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Coverage {
    /// Cells in the mask.
    pub reachable: usize,
    /// Of those, cells seen by at least one robot.
    pub observed: usize,
    /// `observed / reachable` (0 when the mask is empty).
    pub fraction: f64,
    /// Of the observed cells, the fraction seen by more than one robot (0 when none observed).
    pub overlap: f64,
    /// Per robot, the mask cells that robot has seen.
    pub per_robot: Vec<usize>,
    /// Simulated time at which 50 % of the mask had been seen, seconds (`None`: not reached).
    pub t50: Option<f64>,
    /// Same for 90 %.
    pub t90: Option<f64>,
    /// Same for 99 %.
    pub t99: Option<f64>,
}

/// The earliest time by which a `fraction` of the mask's cells had been seen, from their
/// first-seen times.
fn time_to(sorted_times: &[f64], reachable: usize, fraction: f64) -> Option<f64> {
    if reachable == 0 {
        return None;
    }
    let needed = ((fraction * reachable as f64).ceil() as usize).max(1);
    sorted_times
        .get(needed - 1)
        .copied()
        .filter(|t| t.is_finite())
}

pub(crate) fn coverage(obs: &Observations, robots: usize, mask: &Grid<bool>) -> Coverage {
    let mut reachable = 0;
    let mut observed = 0;
    let mut shared = 0;
    let mut per_robot = vec![0usize; robots];
    let mut times = Vec::new();
    for (i, _) in mask.data().iter().enumerate().filter(|(_, m)| **m) {
        reachable += 1;
        let n = obs.observers.get(i).copied().unwrap_or(0);
        if n > 0 {
            observed += 1;
            times.push(obs.first_seen[i]);
            if n > 1 {
                shared += 1;
            }
            for (r, count) in per_robot.iter_mut().enumerate() {
                if obs.seen_by(r, i) {
                    *count += 1;
                }
            }
        }
    }
    times.sort_by(f64::total_cmp);
    Coverage {
        reachable,
        observed,
        fraction: if reachable == 0 {
            0.0
        } else {
            observed as f64 / reachable as f64
        },
        overlap: if observed == 0 {
            0.0
        } else {
            shared as f64 / observed as f64
        },
        per_robot,
        t50: time_to(&times, reachable, 0.5),
        t90: time_to(&times, reachable, 0.9),
        t99: time_to(&times, reachable, 0.99),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_core::GridGeometry;

    #[test]
    fn marks_count_each_robot_once_and_times_follow() {
        let g = GridGeometry::new(10, 1, 1.0, [0.0, 0.0]);
        let mut o = Observations::new(2, 10);
        for i in 0..10 {
            o.mark(0, i, i as f64);
        }
        o.mark(0, 3, 100.0);
        o.mark(1, 3, 100.0);
        o.mark(1, 4, 100.0);
        assert_eq!(o.observers()[3], 2);
        assert_eq!(o.first_seen()[3], 3.0);
        assert!(o.seen_by(1, 4) && !o.seen_by(1, 5) && !o.seen_by(0, 10));
        let mask = Grid::filled(g, true);
        let c = coverage(&o, 2, &mask);
        assert_eq!((c.reachable, c.observed), (10, 10));
        assert!((c.overlap - 0.2).abs() < 1e-12);
        assert_eq!(c.per_robot, vec![10, 2]);
        assert_eq!((c.t50, c.t90, c.t99), (Some(4.0), Some(8.0), Some(9.0)));
    }
}
