//! A submap's occupancy grid: log-odds per cell on an unbounded lattice of the submap's frame
//! (cell `(i, j)` covers `[i·r, (i+1)·r) × [j·r, (j+1)·r)`), growing as scans reach new cells.

use cairn_core::occupancy::SensorModel;
use cairn_core::raycast::traverse;
use cairn_core::{Cell, Grid, GridGeometry};

/// Cells added on each side when the grid grows, so that growth is rare.
const GROW_MARGIN: i64 = 64;
/// Largest side of a grid, cells: bounds memory whatever the scans claim (16,384² cells of
/// 4 + 4 bytes would be 2 GiB; a submap is tens of metres).
pub const MAX_SIDE: i64 = 8192;

/// The update one scan makes: log-odds added at hits and along beams, clamps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Update {
    /// Log-odds added in a hit cell, nats (> 0).
    pub hit: f32,
    /// Log-odds added in a cell a beam passes, nats (< 0).
    pub miss: f32,
    /// Lower clamp, nats.
    pub min: f32,
    /// Upper clamp, nats.
    pub max: f32,
}

impl From<&SensorModel> for Update {
    fn from(m: &SensorModel) -> Self {
        Update {
            hit: m.l_occ as f32,
            miss: m.l_free as f32,
            min: m.l_min as f32,
            max: m.l_max as f32,
        }
    }
}

/// A rectangle of lattice cells: `lo` included, `hi` excluded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bounds {
    /// Lowest cell, included.
    pub lo: [i64; 2],
    /// Highest cell, excluded.
    pub hi: [i64; 2],
}

impl Bounds {
    fn contains(&self, c: [i64; 2]) -> bool {
        c[0] >= self.lo[0] && c[1] >= self.lo[1] && c[0] < self.hi[0] && c[1] < self.hi[1]
    }
    /// Width and height, cells.
    pub fn size(&self) -> [i64; 2] {
        [self.hi[0] - self.lo[0], self.hi[1] - self.lo[1]]
    }
}

/// Log-odds occupancy on a growing window of the lattice; 0 is "never observed".
#[derive(Debug, Clone)]
pub struct ProbabilityGrid {
    resolution: f64,
    bounds: Bounds,
    logodds: Vec<f32>,
    /// Scan number that last touched each cell: a scan updates a cell once.
    stamp: Vec<u32>,
    /// Per cell, the mean position of the hits in it, as a fraction of the cell from its lower
    /// left corner, and how many there were: a wall crosses a cell anywhere, and matching
    /// against the cell's centre instead was off by up to half a cell, a bias each new submap
    /// drew afresh (docs/tuning.md#slam).
    spots: Vec<Spot>,
    /// After [`ProbabilityGrid::freeze`]: each cell's class only (1 occupied, −1 free, 0
    /// unknown), one byte, in place of `logodds` and `stamp`.
    frozen: Vec<i8>,
    /// After [`ProbabilityGrid::freeze`]: the hits' mean position in each occupied cell, 4 bits
    /// a coordinate, by cell index (sorted): the occupied cells are a few percent of a submap.
    frozen_spots: Vec<(u32, u8)>,
    scans: u32,
}

impl ProbabilityGrid {
    /// An empty grid of `resolution` metres per cell.
    pub fn new(resolution: f64) -> Self {
        ProbabilityGrid {
            resolution,
            bounds: Bounds {
                lo: [0, 0],
                hi: [0, 0],
            },
            logodds: Vec::new(),
            stamp: Vec::new(),
            spots: Vec::new(),
            frozen: Vec::new(),
            frozen_spots: Vec::new(),
            scans: 0,
        }
    }

    /// Metres per cell.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The cells held.
    pub fn bounds(&self) -> Bounds {
        self.bounds
    }

    /// The lattice cell of a point of the frame.
    #[inline]
    pub fn cell_of(&self, p: [f64; 2]) -> [i64; 2] {
        [
            (p[0] / self.resolution).floor() as i64,
            (p[1] / self.resolution).floor() as i64,
        ]
    }

    #[inline]
    fn index(&self, c: [i64; 2]) -> Option<usize> {
        self.bounds.contains(c).then(|| {
            let w = (self.bounds.hi[0] - self.bounds.lo[0]) as usize;
            (c[1] - self.bounds.lo[1]) as usize * w + (c[0] - self.bounds.lo[0]) as usize
        })
    }

    /// Log-odds of a cell; 0 outside the grid or where nothing was observed. A frozen grid
    /// answers with its class: 1, −1 or 0.
    #[inline]
    pub fn logodds(&self, c: [i64; 2]) -> f32 {
        self.index(c).map_or(0.0, |i| match self.frozen.get(i) {
            Some(&class) => class as f32,
            None => self.logodds[i],
        })
    }

    /// Where in cell `c` its hits lie on average, as a fraction of the cell (`[0.5, 0.5]`
    /// without hits).
    #[inline]
    pub fn spot(&self, c: [i64; 2]) -> [f64; 2] {
        let Some(i) = self.index(c) else {
            return [0.5, 0.5];
        };
        if !self.frozen.is_empty() {
            return match self
                .frozen_spots
                .binary_search_by_key(&(i as u32), |&(k, _)| k)
            {
                Ok(k) => {
                    let q = self.frozen_spots[k].1;
                    [
                        (f64::from(q >> 4) + 0.5) / 16.0,
                        (f64::from(q & 15) + 0.5) / 16.0,
                    ]
                }
                Err(_) => [0.5, 0.5],
            };
        }
        match self.spots.get(i) {
            Some(s) if s.n > 0 => s.mean(),
            _ => [0.5, 0.5],
        }
    }

    /// Whether the cell was ever observed.
    #[inline]
    pub fn known(&self, c: [i64; 2]) -> bool {
        self.logodds(c) != 0.0
    }

    /// Grows the window to hold `want` (clipped so no side exceeds [`MAX_SIDE`]); returns false
    /// if it cannot.
    fn reserve(&mut self, want: Bounds) -> bool {
        let lo = [
            want.lo[0].min(self.bounds.lo[0]),
            want.lo[1].min(self.bounds.lo[1]),
        ];
        let hi = [
            want.hi[0].max(self.bounds.hi[0]),
            want.hi[1].max(self.bounds.hi[1]),
        ];
        let empty = self.logodds.is_empty();
        let (lo, hi) = if empty { (want.lo, want.hi) } else { (lo, hi) };
        let need = Bounds { lo, hi };
        if !empty && need == self.bounds {
            return true;
        }
        let grown = Bounds {
            lo: [need.lo[0] - GROW_MARGIN, need.lo[1] - GROW_MARGIN],
            hi: [need.hi[0] + GROW_MARGIN, need.hi[1] + GROW_MARGIN],
        };
        let size = grown.size();
        if size[0] > MAX_SIDE || size[1] > MAX_SIDE {
            return false;
        }
        let w = size[0] as usize;
        let mut logodds = vec![0.0f32; w * size[1] as usize];
        let mut stamp = vec![0u32; logodds.len()];
        let mut spots = vec![Spot::default(); logodds.len()];
        let old = self.bounds.size();
        for y in 0..old[1] {
            let src = (y * old[0]) as usize;
            let dst = ((y + self.bounds.lo[1] - grown.lo[1]) as usize) * w
                + (self.bounds.lo[0] - grown.lo[0]) as usize;
            let n = old[0] as usize;
            logodds[dst..dst + n].copy_from_slice(&self.logodds[src..src + n]);
            if !self.stamp.is_empty() {
                stamp[dst..dst + n].copy_from_slice(&self.stamp[src..src + n]);
            }
            if !self.spots.is_empty() {
                spots[dst..dst + n].copy_from_slice(&self.spots[src..src + n]);
            }
        }
        self.bounds = grown;
        self.logodds = logodds;
        self.stamp = stamp;
        self.spots = spots;
        true
    }

    /// Inserts one scan: `origin` is the sensor's position and `hits` the beams' end points,
    /// `rays` the end points of beams without a return (cleared, no hit), all in this grid's
    /// frame. Each cell changes at most once per scan; hits win over misses. Returns false (and
    /// changes nothing) if the scan would grow the grid beyond [`MAX_SIDE`].
    pub fn insert(
        &mut self,
        origin: [f64; 2],
        hits: &[[f64; 2]],
        rays: &[[f64; 2]],
        update: &Update,
    ) -> bool {
        if !self.frozen.is_empty() {
            return false;
        }
        let o = self.cell_of(origin);
        let mut want = Bounds {
            lo: o,
            hi: [o[0] + 1, o[1] + 1],
        };
        for p in hits.iter().chain(rays) {
            let c = self.cell_of(*p);
            want.lo = [want.lo[0].min(c[0]), want.lo[1].min(c[1])];
            want.hi = [want.hi[0].max(c[0] + 1), want.hi[1].max(c[1] + 1)];
        }
        if !self.reserve(want) {
            return false;
        }
        if self.stamp.len() != self.logodds.len() {
            self.stamp = vec![0; self.logodds.len()];
        }
        self.scans = self.scans.wrapping_add(1).max(1);
        let scan = self.scans;
        let r = self.resolution;
        if self.spots.len() != self.logodds.len() {
            self.spots = vec![Spot::default(); self.logodds.len()];
        }
        for p in hits {
            let c = self.cell_of(*p);
            if let Some(i) = self.index(c) {
                self.stamp[i] = scan;
                self.logodds[i] = (self.logodds[i] + update.hit).clamp(update.min, update.max);
                self.spots[i].add([p[0] / r - c[0] as f64, p[1] / r - c[1] as f64]);
            }
        }
        let from = [origin[0] / r, origin[1] / r];
        for (k, p) in hits.iter().chain(rays).enumerate() {
            let is_hit = k < hits.len();
            let to = [p[0] / r, p[1] / r];
            let end = self.cell_of(*p);
            traverse(from, to, |x, y| {
                if is_hit && [x, y] == end {
                    return false;
                }
                if let Some(i) = self.index([x, y])
                    && self.stamp[i] != scan
                {
                    self.stamp[i] = scan;
                    let l = (self.logodds[i] + update.miss).clamp(update.min, update.max);
                    // Keep "observed" distinct from "never observed".
                    self.logodds[i] = if l == 0.0 { -f32::EPSILON } else { l };
                }
                true
            });
        }
        true
    }

    /// The grid as map cells: occupied above `threshold` nats, free below `-threshold`, unknown
    /// between and where never observed; the geometry's origin is the window's corner in this
    /// frame.
    pub fn to_cells(&self, threshold: f32) -> Grid<Cell> {
        let size = self.bounds.size();
        let geometry = GridGeometry::new(
            size[0].max(0) as u32,
            size[1].max(0) as u32,
            self.resolution,
            [
                self.bounds.lo[0] as f64 * self.resolution,
                self.bounds.lo[1] as f64 * self.resolution,
            ],
        );
        let values: Vec<f32> = match self.frozen.is_empty() {
            true => self.logodds.clone(),
            false => self.frozen.iter().map(|&c| c as f32).collect(),
        };
        let data = values
            .iter()
            .map(|&l| {
                if l > threshold {
                    Cell::Occupied
                } else if l < -threshold {
                    Cell::Free
                } else {
                    Cell::Unknown
                }
            })
            .collect();
        Grid::from_vec(geometry, data).unwrap_or_else(|| Grid::filled(geometry, Cell::Unknown))
    }

    /// Bytes held.
    pub fn memory(&self) -> usize {
        self.logodds.capacity() * size_of::<f32>()
            + self.stamp.capacity() * size_of::<u32>()
            + self.spots.capacity() * size_of::<Spot>()
            + self.frozen.capacity()
            + self.frozen_spots.capacity() * size_of::<(u32, u8)>()
    }

    /// Keeps only each cell's class (occupied, free, unknown: what matching reads), one byte a
    /// cell instead of eight, for a submap no scan goes into again; inserts are refused after.
    pub fn freeze(&mut self) {
        if self.frozen.is_empty() && !self.logodds.is_empty() {
            self.frozen = self
                .logodds
                .iter()
                .map(|&l| (l > 0.0) as i8 - (l < 0.0) as i8)
                .collect();
            let q = |v: u16| (v >> 12) as u8;
            self.frozen_spots = self
                .frozen
                .iter()
                .zip(&self.spots)
                .enumerate()
                .filter(|(_, (class, s))| **class == 1 && s.n > 0)
                .map(|(i, (_, s))| (i as u32, (q(s.x) << 4) | q(s.y)))
                .collect();
            self.logodds = Vec::new();
            self.stamp = Vec::new();
            self.spots = Vec::new();
        }
    }
}

/// The mean position of a cell's hits within it (in 1/65536 of the cell) and their count
/// (saturating: the mean has long settled by then).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Spot {
    x: u16,
    y: u16,
    n: u16,
}

impl Spot {
    const SCALE: f64 = 65536.0;

    /// One more hit at `f`, a fraction of the cell (in `[0, 1)`).
    fn add(&mut self, f: [f64; 2]) {
        self.n = self.n.saturating_add(1);
        let n = f64::from(self.n);
        let step = |old: u16, v: f64| {
            let m = f64::from(old) / Self::SCALE;
            let m = m + (v.clamp(0.0, 1.0) - m) / n;
            (m * Self::SCALE).round().clamp(0.0, Self::SCALE - 1.0) as u16
        };
        self.x = step(self.x, f[0]);
        self.y = step(self.y, f[1]);
    }

    fn mean(&self) -> [f64; 2] {
        [
            (f64::from(self.x) + 0.5) / Self::SCALE,
            (f64::from(self.y) + 0.5) / Self::SCALE,
        ]
    }
}

/// Probability of occupancy from log-odds.
#[inline]
pub fn probability(l: f32) -> f32 {
    1.0 / (1.0 + (-l).exp())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn update() -> Update {
        Update::from(&SensorModel::default())
    }

    #[test]
    fn a_scan_marks_its_hit_and_clears_the_beam() {
        let mut g = ProbabilityGrid::new(0.1);
        assert!(g.insert([0.05, 0.05], &[[1.05, 0.05]], &[[0.05, 2.05]], &update()));
        assert!(g.logodds(g.cell_of([1.05, 0.05])) > 0.0);
        assert!(g.logodds(g.cell_of([0.55, 0.05])) < 0.0);
        assert!(g.logodds(g.cell_of([0.05, 1.95])) < 0.0);
        // No hit at the end of a beam without a return.
        assert!(g.logodds(g.cell_of([0.05, 2.05])) <= 0.0);
        assert!(!g.known(g.cell_of([3.0, 3.0])));
    }

    #[test]
    fn growing_keeps_what_was_inserted() {
        let mut g = ProbabilityGrid::new(0.05);
        g.insert([0.0, 0.0], &[[1.0, 0.0]], &[], &update());
        let before = g.logodds(g.cell_of([1.0, 0.0]));
        g.insert([0.0, 0.0], &[[-20.0, 15.0]], &[], &update());
        assert_eq!(g.logodds(g.cell_of([1.0, 0.0])), before);
        assert!(g.logodds(g.cell_of([-20.0, 15.0])) > 0.0);
    }

    #[test]
    fn a_scan_beyond_the_size_limit_changes_nothing() {
        let mut g = ProbabilityGrid::new(0.05);
        g.insert([0.0, 0.0], &[[1.0, 0.0]], &[], &update());
        let b = g.bounds();
        assert!(!g.insert([0.0, 0.0], &[[1e6, 0.0]], &[], &update()));
        assert_eq!(g.bounds(), b);
    }

    #[test]
    fn a_frozen_grid_keeps_the_classes_and_refuses_inserts() {
        let mut g = ProbabilityGrid::new(0.1);
        g.insert([0.05, 0.05], &[[1.05, 0.05]], &[], &update());
        let (hit, free, far) = (
            g.cell_of([1.05, 0.05]),
            g.cell_of([0.55, 0.05]),
            g.cell_of([3.0, 3.0]),
        );
        let before = g.memory();
        g.freeze();
        assert!(g.memory() * 4 < before);
        assert_eq!(
            (g.logodds(hit), g.logodds(free), g.logodds(far)),
            (1.0, -1.0, 0.0)
        );
        assert!(!g.insert([0.05, 0.05], &[[0.55, 0.05]], &[], &update()));
        assert_eq!(g.logodds(free), -1.0);
    }

    #[test]
    fn a_hit_wins_over_a_miss_of_the_same_scan() {
        let mut g = ProbabilityGrid::new(0.1);
        // The second beam passes through the first beam's hit cell.
        g.insert([0.05, 0.05], &[[0.55, 0.05], [1.05, 0.05]], &[], &update());
        assert!(g.logodds(g.cell_of([0.55, 0.05])) > 0.0);
    }
}
