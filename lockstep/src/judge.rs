//! The bench's judgement of a run beyond its coverage times: the longest time a robot tried and
//! got nowhere while there was still something to see (`max_stall_s`), and the longest flat
//! stretch of the coverage curve before the run reached 99 % or ended (`max_flat_s`).
//!
//! Both are measured on the world's ground truth, not on what the agents believe, so a robot
//! that is sure it is on its way but circles at a gap counts as stalled.
//!
//! **Progress.** Once per simulated second each robot that is trying (it has a goal: driving or
//! yielding) while reachable unseen cells remain is asked two things: did it see a cell no robot
//! had seen (discovery), and is it at least [`PROGRESS_M`] closer to its current goal than it
//! has ever been to that place, along the world's drivable centres (the geodesic the world's
//! reachability uses)? Either is progress. The meter remembers the last [`PLACES_KEPT`] goal
//! places (goals within [`SAME_PLACE_M`] of each other are one place) with the robot's best
//! distance to each. A place seen for the first time starts from the robot's distance to it at
//! its last progress; a discovery forgets them all (a return to one later is a new trip). So a
//! new goal does not reset the clock, a robot whose goal flips without
//! it ever getting anywhere stays stalled, and so does one that shuttles between two places,
//! getting closer to each in turn but never closer than it was before (traced on a city map: a
//! robot driving back and forth along a 10 m street for 500 s, every leg "progress" towards the
//! goal of the moment). A robot that is not trying (waiting for an assignment, done, no pose)
//! is not stalled: its clock restarts when it starts trying again.

use std::collections::VecDeque;

use cairn_core::Grid;

/// Geodesic progress towards the goal that counts, metres: more than twice the body's diameter
/// of a 0.2 m-radius robot, so rocking at a gap does not count, less than two seconds of
/// driving at 0.5 m/s, so a robot on its way always makes it between two samples a few apart.
pub const PROGRESS_M: f64 = 1.0;

/// A goal that moved less than this is the same goal (its distances are kept), metres: viewpoints
/// shift a little as the frontier they look at is explored.
const SAME_GOAL_M: f64 = 0.5;

/// Goals within this of a remembered place are that place (its best distance holds), metres:
/// a frontier's viewpoint creeps by a metre or two between cycles as its cells are seen, and a
/// robot sent back and forth between two frontiers must not earn progress from every variant.
/// Four body diameters of a 0.25 m robot, well under the 6 m sensing range that separates
/// places a robot would see differently.
pub const SAME_PLACE_M: f64 = 2.0;

/// Goal places remembered per robot (the least recently sought forgotten first).
pub const PLACES_KEPT: usize = 8;

/// Coverage gain below which a stretch of the curve is flat: 0.1 % of the reachable cells.
pub const FLAT_GAIN: f64 = 0.001;

/// The coverage up to which flat stretches count (`max_flat_s`): the t99 level.
pub const FLAT_UNTIL: f64 = 0.99;

/// What the meter needs of one robot at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// True position, world metres.
    pub position: [f64; 2],
    /// The agent's goal, world metres (`None`: it has none).
    pub goal: Option<[f64; 2]>,
    /// Whether it is trying to get somewhere: it has a goal and is driving or yielding, and
    /// reachable unseen cells remain.
    pub trying: bool,
    /// Cells this robot was the first to see, so far.
    pub discovered: u64,
}

#[derive(Debug, Clone)]
struct Progress {
    /// Since when the robot has been trying without progress (`None`: not trying).
    since: Option<f64>,
    /// Where it was at its last progress.
    anchor: [f64; 2],
    discovered: u64,
    /// The places sought lately, the most recently sought last.
    places: Vec<Place>,
    longest: f64,
}

/// A goal place the robot sought, with its distances and the robot's best distance to it.
#[derive(Debug, Clone)]
struct Place {
    /// The goal the distances are to (the place's latest goal).
    goal: [f64; 2],
    /// Steps along the drivable centres to `goal` (`u32::MAX` where it cannot be reached).
    steps: Vec<u32>,
    /// The robot's distance to the place at its last progress towards it, metres.
    best: f64,
}

/// Measures `max_stall_s` over a run, one [`Sample`] per robot per simulated second.
#[derive(Debug, Clone)]
pub struct StallMeter {
    centres: Grid<bool>,
    robots: Vec<Progress>,
}

impl StallMeter {
    /// A meter for `robots` robots on a world whose drivable centres are `centres`
    /// ([`crate::world::World::drivable_centres`]).
    pub fn new(centres: Grid<bool>, robots: usize) -> Self {
        let p = Progress {
            since: None,
            anchor: [f64::NAN; 2],
            discovered: 0,
            places: Vec::new(),
            longest: 0.0,
        };
        Self {
            centres,
            robots: vec![p; robots],
        }
    }

    /// Takes robot `robot`'s sample at sim time `t` (robots beyond the fleet are ignored).
    pub fn sample(&mut self, t: f64, robot: usize, s: Sample) {
        let centres = &self.centres;
        let Some(p) = self.robots.get_mut(robot) else {
            return;
        };
        let discovered = s.discovered > p.discovered;
        p.discovered = s.discovered;
        let goal = match s.goal {
            Some(g) if s.trying => g,
            _ => {
                p.since = None;
                return;
            }
        };
        let Some(since) = p.since else {
            p.since = Some(t);
            p.anchor = s.position;
            return;
        };
        if discovered {
            // Something new was seen: the places sought before are history, a return to one
            // of them later is a new trip.
            p.places.clear();
            p.since = Some(t);
            p.anchor = s.position;
        }
        let known = p
            .places
            .iter()
            .position(|q| dist(q.goal, goal) <= SAME_PLACE_M);
        let mut place = match known {
            Some(i) => p.places.remove(i),
            None => {
                let steps = distances_to(centres, goal);
                let best = distance(centres, &steps, goal, p.anchor);
                Place { goal, steps, best }
            }
        };
        if dist(place.goal, goal) > SAME_GOAL_M {
            // The place's goal crept: distances to where it is now, the best distance kept.
            place.goal = goal;
            place.steps = distances_to(centres, goal);
        }
        let now = distance(centres, &place.steps, goal, s.position);
        let closer = now <= place.best - PROGRESS_M;
        if closer {
            place.best = now;
        }
        p.places.push(place);
        if p.places.len() > PLACES_KEPT {
            p.places.remove(0);
        }
        if closer {
            p.since = Some(t);
            p.anchor = s.position;
        } else if !discovered {
            p.longest = p.longest.max(t - since);
        }
    }

    /// The longest any robot tried without progress, seconds.
    pub fn max_stall(&self) -> f64 {
        self.robots.iter().map(|p| p.longest).fold(0.0, f64::max)
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The drivable centre nearest to world `p` within two cells, as an index.
fn snap(centres: &Grid<bool>, p: [f64; 2]) -> Option<usize> {
    let g = centres.geometry();
    let (cx, cy) = g.world_to_cell(p[0], p[1]);
    let mut best: Option<(i64, usize)> = None;
    for dy in -2..=2i64 {
        for dx in -2..=2i64 {
            let (x, y) = (cx + dx, cy + dy);
            if centres.get(x, y).copied() == Some(true)
                && let Some(i) = g.index(x, y)
            {
                let d = dx * dx + dy * dy;
                if best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, i));
                }
            }
        }
    }
    best.map(|(_, i)| i)
}

/// 4-connected step counts over the drivable centres from the one nearest `goal`.
fn distances_to(centres: &Grid<bool>, goal: [f64; 2]) -> Vec<u32> {
    let g = *centres.geometry();
    let mut d = vec![u32::MAX; g.len()];
    let Some(start) = snap(centres, goal) else {
        return d;
    };
    let cells = centres.data();
    d[start] = 0;
    let mut queue = VecDeque::from([start]);
    while let Some(i) = queue.pop_front() {
        let (x, y) = g.coords(i);
        let (x, y) = (i64::from(x), i64::from(y));
        for (nx, ny) in [(x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)] {
            if let Some(ni) = g.index(nx, ny)
                && cells[ni]
                && d[ni] == u32::MAX
            {
                d[ni] = d[i] + 1;
                queue.push_back(ni);
            }
        }
    }
    d
}

/// The distance from world `p` to `goal` along the drivable centres (`steps`), metres; the
/// straight line where the geodesic does not reach (a goal drawn off the drivable centres).
fn distance(centres: &Grid<bool>, steps: &[u32], goal: [f64; 2], p: [f64; 2]) -> f64 {
    geodesic(centres, steps, p).unwrap_or_else(|| dist(p, goal))
}

/// The geodesic distance from world `p` to the goal of `d`, metres (`None`: unreachable).
fn geodesic(centres: &Grid<bool>, d: &[u32], p: [f64; 2]) -> Option<f64> {
    let i = snap(centres, p)?;
    let steps = *d.get(i)?;
    (steps != u32::MAX).then(|| f64::from(steps) * centres.resolution())
}

/// The longest stretch of a coverage curve (`(t, fraction)` samples in time order) over which
/// coverage rose by less than [`FLAT_GAIN`], up to the first sample at or above `until` (the run's
/// end when none is), seconds.
pub fn max_flat(curve: &[(f64, f64)], until: f64) -> f64 {
    let end = curve
        .iter()
        .position(|&(_, c)| c >= until)
        .map_or(curve.len(), |i| i + 1);
    let curve = &curve[..end];
    let mut longest = 0.0f64;
    let mut a = 0;
    for b in 0..curve.len() {
        while curve[b].1 - curve[a].1 >= FLAT_GAIN {
            a += 1;
        }
        longest = longest.max(curve[b].0 - curve[a].0);
    }
    longest
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_core::GridGeometry;

    /// A 20 m × 1 m corridor at 0.5 m per cell, all drivable.
    fn corridor() -> Grid<bool> {
        Grid::filled(GridGeometry::new(40, 2, 0.5, [0.0, 0.0]), true)
    }

    fn trying(x: f64, goal: f64, discovered: u64) -> Sample {
        Sample {
            position: [x, 0.25],
            goal: Some([goal, 0.25]),
            trying: true,
            discovered,
        }
    }

    #[test]
    fn driving_to_the_goal_is_progress_and_rocking_on_the_spot_is_not() {
        let mut m = StallMeter::new(corridor(), 2);
        for k in 0..40u32 {
            let t = f64::from(k);
            // Robot 0 drives at 0.5 m/s; robot 1 rocks ±0.4 m around x = 2.
            m.sample(t, 0, trying(0.25 + 0.5 * t, 19.75, 0));
            let rock = if k.is_multiple_of(2) { 1.6 } else { 2.4 };
            m.sample(t, 1, trying(rock, 19.75, 0));
        }
        assert!(m.robots[0].longest <= 2.0, "{}", m.robots[0].longest);
        assert_eq!(m.robots[1].longest, 39.0);
        assert_eq!(m.max_stall(), 39.0);
    }

    #[test]
    fn discovery_is_progress_and_a_flipping_goal_is_not() {
        let mut m = StallMeter::new(corridor(), 2);
        for t in 0..30u32 {
            let tf = f64::from(t);
            // Robot 0 stands still but sees something new every second.
            m.sample(tf, 0, trying(5.0, 19.75, u64::from(t)));
            // Robot 1 stands still while its goal flips end to end.
            let goal = if t % 2 == 0 { 0.25 } else { 19.75 };
            m.sample(tf, 1, trying(10.0, goal, 7));
        }
        assert_eq!(m.robots[0].longest, 0.0);
        assert_eq!(m.robots[1].longest, 29.0);
    }

    #[test]
    fn shuttling_between_two_goals_is_no_progress() {
        let mut m = StallMeter::new(corridor(), 2);
        // Robot 0 drives back and forth between x = 5 and x = 15 at 0.5 m/s, its goal flipping
        // to the far end at each turn (goals at 2 and 18: never reached); robot 1 drives the
        // same legs but each to a new place further on, discovering on arrival.
        let mut x = 5.0;
        let mut east = true;
        for k in 0..200u32 {
            let t = f64::from(k);
            x += if east { 0.5 } else { -0.5 };
            if x >= 15.0 || x <= 5.0 {
                east = !east;
            }
            let goal = if east { 18.0 } else { 2.0 };
            m.sample(t, 0, trying(x, goal, 0));
            m.sample(
                t,
                1,
                trying(0.25 + (0.5 * t) % 19.0, 19.75, u64::from(k / 20)),
            );
        }
        // Two legs of progress (each goal's first approach), then none.
        assert!(m.robots[0].longest >= 150.0, "{}", m.robots[0].longest);
        assert!(m.robots[1].longest <= 20.0, "{}", m.robots[1].longest);
    }

    #[test]
    fn not_trying_restarts_the_clock() {
        let mut m = StallMeter::new(corridor(), 1);
        for t in 0..50 {
            let mut s = trying(5.0, 19.75, 0);
            // Waiting for an assignment from t = 20 to 24.
            s.trying = !(20..25).contains(&t);
            m.sample(f64::from(t), 0, s);
        }
        assert_eq!(m.max_stall(), 24.0);
    }

    #[test]
    fn flat_stretches_stop_at_the_end_fraction() {
        let curve: Vec<(f64, f64)> = (0..=100)
            .map(|t| {
                let c = match t {
                    0..=10 => 0.05 * f64::from(t),
                    11..=60 => 0.5,
                    61..=70 => 0.5 + 0.05 * f64::from(t - 60),
                    _ => 1.0,
                };
                (f64::from(t), c)
            })
            .collect();
        // Flat from 10 to 60; the flat tail after reaching 99 % does not count.
        assert_eq!(max_flat(&curve, 0.99), 50.0);
        // Without an end fraction in reach the tail counts.
        assert_eq!(max_flat(&curve[..=80], 1.5), 50.0);
        let tail: Vec<(f64, f64)> = (0..=100).map(|t| (f64::from(t), 0.3)).collect();
        assert_eq!(max_flat(&tail, 0.99), 100.0);
    }
}
