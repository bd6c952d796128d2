//! Inflation of obstacles by the robot radius into a traversability map.

use super::PlanningError;
use crate::grid::{Cell, Grid, GridGeometry};

/// How unknown cells are treated when planning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UnknownPolicy {
    /// Unknown cells cannot be entered but do not inflate: free cells next to unknown space (the
    /// frontier) stay reachable. The usual choice for exploration, which plans through known free
    /// space to viewpoints on the known/unknown border.
    Blocked,
    /// Unknown cells are obstacles and inflate like occupied ones (conservative navigation).
    Obstacle,
    /// Unknown cells can be entered at `factor` (≥ 1) times the move length and do not inflate
    /// (optimistic planning through unexplored space).
    Penalty(f64),
}

/// What a planner may do with one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Passage {
    /// Cannot be entered.
    Blocked = 0,
    /// Known free with clearance; entered at the plain move length.
    Free = 1,
    /// Unknown, entered at the unknown-cell penalty factor.
    Penalised = 2,
    /// Known free, but nearer an obstacle than the robot likes to be (the [`TightBand`]): it may
    /// stand there, entered at the band's cost factor, so paths keep their distance from walls
    /// where there is room and still pass where there is not.
    Tight = 3,
}

/// A soft band around the blocked cells of [`inflate_banded`]: free cells whose centre lies
/// within `radius_m` of an obstacle cell's centre, but outside the blocking radius, become
/// [`Passage::Tight`] and cost `factor` times the move length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TightBand {
    /// Outer radius of the band, between cell centres, metres (at least the blocking radius).
    pub radius_m: f64,
    /// Cost factor of a tight cell (finite, at least 1).
    pub factor: f64,
}

/// A traversability map: which cells a robot of a given radius may occupy, and at what cost.
///
/// Stored with a one-cell border of blocked cells so that searches need no bounds checks.
#[derive(Clone, PartialEq)]
pub struct Traversability {
    geometry: GridGeometry,
    stride: usize,
    /// Padded `(width + 2) × (height + 2)` row-major [`Passage`] values.
    cells: Vec<u8>,
    unknown_factor: f64,
    tight_factor: f64,
}

impl std::fmt::Debug for Traversability {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Traversability")
            .field("geometry", &self.geometry)
            .field("unknown_factor", &self.unknown_factor)
            .field("tight_factor", &self.tight_factor)
            .finish_non_exhaustive()
    }
}

impl Traversability {
    /// Builds a map from explicit passages (tests, simulators, custom inflation).
    ///
    /// `unknown_factor` is the cost factor of [`Passage::Penalised`] cells; it must be finite and
    /// at least 1.
    pub fn from_passages(
        passages: &Grid<Passage>,
        unknown_factor: f64,
    ) -> Result<Self, PlanningError> {
        if !(unknown_factor.is_finite() && unknown_factor >= 1.0) {
            return Err(PlanningError::InvalidPenalty(unknown_factor));
        }
        let mut t = Self::blank(*passages.geometry(), unknown_factor)?;
        let w = passages.width() as usize;
        for (y, row) in passages.data().chunks_exact(w.max(1)).enumerate() {
            let base = (y + 1) * t.stride + 1;
            for (x, p) in row.iter().enumerate() {
                t.cells[base + x] = *p as u8;
            }
        }
        Ok(t)
    }

    fn blank(geometry: GridGeometry, unknown_factor: f64) -> Result<Self, PlanningError> {
        let too_large = PlanningError::GridTooLarge {
            width: geometry.width,
            height: geometry.height,
        };
        let stride = geometry.width as usize + 2;
        let len = stride
            .checked_mul(geometry.height as usize + 2)
            .ok_or(too_large.clone())?;
        // Searches index cells with u32 to halve their queue entries.
        if len > u32::MAX as usize {
            return Err(too_large);
        }
        Ok(Self {
            geometry,
            stride,
            cells: vec![Passage::Blocked as u8; len],
            unknown_factor,
            tight_factor: 1.0,
        })
    }

    /// Placement and size (of the unpadded grid).
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Cost factor of [`Passage::Penalised`] cells.
    pub fn unknown_factor(&self) -> f64 {
        self.unknown_factor
    }

    /// Cost factor of [`Passage::Tight`] cells (1 unless the map was inflated with a
    /// [`TightBand`] or given one by [`Traversability::set_tight_factor`]).
    pub fn tight_factor(&self) -> f64 {
        self.tight_factor
    }

    /// Sets the cost factor of [`Passage::Tight`] cells; it must be finite and at least 1.
    pub fn set_tight_factor(&mut self, factor: f64) -> Result<(), PlanningError> {
        if !(factor.is_finite() && factor >= 1.0) {
            return Err(PlanningError::InvalidPenalty(factor));
        }
        self.tight_factor = factor;
        Ok(())
    }

    /// The cost factor of entering a cell, indexed by its [`Passage`] value (0 for blocked).
    #[inline]
    pub(crate) fn factors(&self) -> [f64; 4] {
        [0.0, 1.0, self.unknown_factor, self.tight_factor]
    }

    /// The largest cost factor of any passage.
    pub(crate) fn max_factor(&self) -> f64 {
        self.unknown_factor.max(self.tight_factor)
    }

    /// The passage at `(x, y)`; cells outside the grid are [`Passage::Blocked`].
    #[inline]
    pub fn passage(&self, x: i64, y: i64) -> Passage {
        if !self.geometry.contains(x, y) {
            return Passage::Blocked;
        }
        match self.cells[self.padded(x, y)] {
            1 => Passage::Free,
            2 => Passage::Penalised,
            3 => Passage::Tight,
            _ => Passage::Blocked,
        }
    }

    /// `Ok` if a search may start at `start`: a cell of the grid the robot can stand on.
    pub fn check_start(&self, start: (i64, i64)) -> Result<(), PlanningError> {
        let g = &self.geometry;
        if !g.contains(start.0, start.1) {
            return Err(PlanningError::OutsideGrid {
                x: start.0,
                y: start.1,
                width: g.width,
                height: g.height,
            });
        }
        if !self.is_traversable(start.0, start.1) {
            return Err(PlanningError::StartBlocked {
                x: start.0,
                y: start.1,
            });
        }
        Ok(())
    }

    /// Whether a robot may stand on `(x, y)`.
    #[inline]
    pub fn is_traversable(&self, x: i64, y: i64) -> bool {
        self.passage(x, y) != Passage::Blocked
    }

    /// Cost factor of entering `(x, y)`, or `None` when it is blocked.
    pub fn factor(&self, x: i64, y: i64) -> Option<f64> {
        match self.passage(x, y) {
            Passage::Blocked => None,
            Passage::Free => Some(1.0),
            Passage::Penalised => Some(self.unknown_factor),
            Passage::Tight => Some(self.tight_factor),
        }
    }

    /// Whether the move from `from` to the neighbouring `to` is allowed: both traversable and,
    /// for a diagonal, both cells it squeezes between traversable too.
    pub fn move_allowed(&self, from: (i64, i64), to: (i64, i64)) -> bool {
        let dx = to.0 - from.0;
        let dy = to.1 - from.1;
        if dx.abs() > 1 || dy.abs() > 1 || (dx == 0 && dy == 0) {
            return false;
        }
        if !self.is_traversable(from.0, from.1) || !self.is_traversable(to.0, to.1) {
            return false;
        }
        dx == 0
            || dy == 0
            || (self.is_traversable(from.0 + dx, from.1)
                && self.is_traversable(from.0, from.1 + dy))
    }

    /// Blocks what [`inflate`] blocks around an obstacle, for each in-grid cell of `cells`
    /// (cells outside the grid are skipped): the cell itself and every cell whose centre lies
    /// within `radius_m` of its centre.
    ///
    /// Inflation only ever adds blocked cells, so inflating a grid and then blocking the discs
    /// of some extra cells blocks exactly the cells that marking those cells occupied and then
    /// inflating blocks (no [`TightBand`] is drawn around them). One inflation can so serve
    /// several sets of extra obstacles.
    pub fn block_discs(
        &mut self,
        cells: &[(i64, i64)],
        radius_m: f64,
    ) -> Result<(), PlanningError> {
        if !(radius_m.is_finite() && radius_m >= 0.0) {
            return Err(PlanningError::InvalidRadius(radius_m));
        }
        let (w, h) = (
            i64::from(self.geometry.width),
            i64::from(self.geometry.height),
        );
        let spans = disc_spans(radius_m, self.geometry.resolution);
        for &(x, y) in cells {
            if !(0..w).contains(&x) || !(0..h).contains(&y) {
                continue;
            }
            self.fill_disc(x, y, &spans);
        }
        Ok(())
    }

    /// Blocks the disc `spans` (see [`disc_spans`]) centred on in-grid cell `(x, y)`, clipped
    /// to the grid.
    #[inline]
    fn fill_disc(&mut self, x: i64, y: i64, spans: &[(i64, i64)]) {
        let (w, h) = (
            i64::from(self.geometry.width),
            i64::from(self.geometry.height),
        );
        for &(dy, span) in spans {
            let yy = y + dy;
            if !(0..h).contains(&yy) {
                continue;
            }
            let x0 = (x - span).max(0) as usize;
            let x1 = (x + span).min(w - 1) as usize;
            let base = (yy as usize + 1) * self.stride + 1;
            self.cells[base + x0..=base + x1].fill(Passage::Blocked as u8);
        }
    }

    /// [`Traversability::fill_disc`] with the band: the cells of `band` (spans of the band's
    /// outer disc) outside `spans` turn from [`Passage::Free`] into [`Passage::Tight`].
    #[inline]
    fn fill_banded(&mut self, x: i64, y: i64, spans: &[(i64, i64)], band: &[(i64, i64)]) {
        let (w, h) = (
            i64::from(self.geometry.width),
            i64::from(self.geometry.height),
        );
        let inner = (band.len() - spans.len()) / 2;
        for (k, &(dy, outer)) in band.iter().enumerate() {
            let yy = y + dy;
            if !(0..h).contains(&yy) {
                continue;
            }
            // The blocking disc's half-width on this row, if it reaches it.
            let hard = k
                .checked_sub(inner)
                .and_then(|i| spans.get(i))
                .map_or(-1, |s| s.1);
            let base = (yy as usize + 1) * self.stride + 1;
            let (x0, x1) = ((x - outer).max(0), (x + outer).min(w - 1));
            // The blocked run is one fill, as in `fill_disc`; only the ring's few cells are
            // looked at one by one.
            let (h0, h1) = if hard >= 0 {
                ((x - hard).max(0), (x + hard).min(w - 1))
            } else {
                (x1 + 1, x1)
            };
            for xx in (x0..h0.min(x1 + 1)).chain((h1 + 1).max(x0)..=x1) {
                let c = &mut self.cells[base + xx as usize];
                if *c == Passage::Free as u8 {
                    *c = Passage::Tight as u8;
                }
            }
            if h0 <= h1 {
                self.cells[base + h0 as usize..=base + h1 as usize].fill(Passage::Blocked as u8);
            }
        }
    }

    #[inline]
    pub(crate) fn padded(&self, x: i64, y: i64) -> usize {
        (y as usize + 1) * self.stride + x as usize + 1
    }

    #[inline]
    pub(crate) fn stride(&self) -> usize {
        self.stride
    }

    #[inline]
    pub(crate) fn raw(&self) -> &[u8] {
        &self.cells
    }

    /// Unpadded coordinates of a padded index.
    #[inline]
    pub(crate) fn unpad(&self, index: usize) -> (i64, i64) {
        (
            (index % self.stride) as i64 - 1,
            (index / self.stride) as i64 - 1,
        )
    }
}

/// Cell offsets `(dx, dy)` of a disc of `radius_m` metres on a grid of `resolution`: every
/// offset whose cell centre lies within the radius of the centre cell's centre. Inflation and
/// viewpoint clearance use this one definition so they agree.
pub fn disc_offsets(radius_m: f64, resolution: f64) -> Vec<(i64, i64)> {
    let r = radius_m / resolution;
    if !(r.is_finite() && r >= 0.0) {
        return vec![(0, 0)];
    }
    let ri = r.floor() as i64;
    let r2 = r * r;
    let mut out = Vec::new();
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            if ((dx * dx + dy * dy) as f64) <= r2 {
                out.push((dx, dy));
            }
        }
    }
    out
}

/// Half-width of each row of the disc: for `dy` in `-r..=r`, cells `dx` with `|dx| ≤ span`.
fn disc_spans(radius_m: f64, resolution: f64) -> Vec<(i64, i64)> {
    let r = radius_m / resolution;
    let ri = r.floor() as i64;
    let r2 = r * r;
    (-ri..=ri)
        .map(|dy| {
            let mut span = 0;
            while (((span + 1) * (span + 1) + dy * dy) as f64) <= r2 {
                span += 1;
            }
            (dy, span)
        })
        .collect()
}

/// Inflates obstacles by `radius_m`: a cell is blocked when it is an obstacle or its centre lies
/// within `radius_m` of an obstacle cell's centre. Occupied cells are obstacles; unknown cells
/// follow `policy`. Cells outside the grid are blocked but do not inflate (the snapshot is
/// assumed to cover everything observed).
pub fn inflate(
    grid: &Grid<Cell>,
    radius_m: f64,
    policy: UnknownPolicy,
) -> Result<Traversability, PlanningError> {
    inflate_banded(grid, radius_m, None, policy)
}

/// [`inflate`], and with `band` the free cells within the band's radius of an obstacle (and
/// outside `radius_m`) [`Passage::Tight`].
pub fn inflate_banded(
    grid: &Grid<Cell>,
    radius_m: f64,
    band: Option<TightBand>,
    policy: UnknownPolicy,
) -> Result<Traversability, PlanningError> {
    if !(radius_m.is_finite() && radius_m >= 0.0) {
        return Err(PlanningError::InvalidRadius(radius_m));
    }
    if let Some(b) = band
        && !(b.radius_m.is_finite() && b.radius_m >= radius_m)
    {
        return Err(PlanningError::InvalidRadius(b.radius_m));
    }
    let factor = match policy {
        UnknownPolicy::Penalty(f) => {
            if !(f.is_finite() && f >= 1.0) {
                return Err(PlanningError::InvalidPenalty(f));
            }
            f
        }
        _ => 1.0,
    };
    let mut t = Traversability::blank(*grid.geometry(), factor)?;
    if let Some(b) = band {
        t.set_tight_factor(b.factor)?;
    }
    let w = grid.width() as usize;
    let h = grid.height() as usize;
    if w == 0 || h == 0 {
        return Ok(t);
    }
    let unknown_passage = match policy {
        UnknownPolicy::Penalty(_) => Passage::Penalised,
        _ => Passage::Blocked,
    };
    let unknown_inflates = policy == UnknownPolicy::Obstacle;
    let inflating = |c: Cell| c == Cell::Occupied || (unknown_inflates && c == Cell::Unknown);
    let data = grid.data();
    for (y, row) in data.chunks_exact(w).enumerate() {
        let base = (y + 1) * t.stride + 1;
        for (x, c) in row.iter().enumerate() {
            t.cells[base + x] = match c {
                Cell::Free => Passage::Free as u8,
                Cell::Unknown => unknown_passage as u8,
                Cell::Occupied => Passage::Blocked as u8,
            };
        }
    }
    let spans = disc_spans(radius_m, grid.resolution());
    let band_spans = band.map(|b| disc_spans(b.radius_m, grid.resolution()));
    let trivial = |s: &[(i64, i64)]| s.len() <= 1 && s.first().is_none_or(|s| s.1 == 0);
    if trivial(&spans) && band_spans.as_deref().is_none_or(trivial) {
        // Radius below one cell: only the obstacles themselves block.
        if unknown_inflates {
            for (y, row) in data.chunks_exact(w).enumerate() {
                let base = (y + 1) * t.stride + 1;
                for (x, c) in row.iter().enumerate() {
                    if *c == Cell::Unknown {
                        t.cells[base + x] = Passage::Blocked as u8;
                    }
                }
            }
        }
        return Ok(t);
    }
    // Stamping a disc only around obstacle cells with a non-obstacle 4-neighbour covers every
    // cell any obstacle covers: the obstacle nearest a covered cell always has a 4-neighbour
    // closer to that cell, which is therefore not an obstacle. This skips wall interiors and,
    // under `Obstacle`, the bulk of unknown space.
    let at = |x: usize, y: usize| data[y * w + x];
    for y in 0..h {
        for x in 0..w {
            if !inflating(at(x, y)) {
                continue;
            }
            let boundary = (x > 0 && !inflating(at(x - 1, y)))
                || (x + 1 < w && !inflating(at(x + 1, y)))
                || (y > 0 && !inflating(at(x, y - 1)))
                || (y + 1 < h && !inflating(at(x, y + 1)));
            if !boundary {
                // Interior obstacles are blocked by their own class already, except unknown
                // cells under a penalty policy, which never get here.
                if unknown_inflates {
                    t.cells[(y + 1) * t.stride + x + 1] = Passage::Blocked as u8;
                }
                continue;
            }
            match &band_spans {
                Some(b) => t.fill_banded(x as i64, y as i64, &spans, b),
                None => t.fill_disc(x as i64, y as i64, &spans),
            }
        }
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geom(w: u32, h: u32) -> GridGeometry {
        GridGeometry::new(w, h, 0.1, [0.0, 0.0])
    }

    /// Obviously-correct inflation: every obstacle stamps its full disc.
    fn naive(grid: &Grid<Cell>, radius: f64, policy: UnknownPolicy) -> Vec<Passage> {
        let g = grid.geometry();
        let offs = disc_offsets(radius, g.resolution);
        let mut out = Vec::new();
        for y in 0..g.height as i64 {
            for x in 0..g.width as i64 {
                let near_obstacle = offs.iter().any(|&(dx, dy)| {
                    matches!(grid.get(x + dx, y + dy), Some(Cell::Occupied))
                        || (policy == UnknownPolicy::Obstacle
                            && matches!(grid.get(x + dx, y + dy), Some(Cell::Unknown)))
                });
                let own = grid.get(x, y).copied().unwrap_or_default();
                out.push(if near_obstacle || own == Cell::Occupied {
                    Passage::Blocked
                } else if own == Cell::Unknown {
                    match policy {
                        UnknownPolicy::Penalty(_) => Passage::Penalised,
                        _ => Passage::Blocked,
                    }
                } else {
                    Passage::Free
                });
            }
        }
        out
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn boundary_stamping_equals_naive(
            cells in proptest::collection::vec(0u8..3, 12 * 9),
            radius in 0.0f64..0.45,
            policy in 0u8..3,
        ) {
            let data = cells.iter().map(|c| match c { 0 => Cell::Unknown, 1 => Cell::Free, _ => Cell::Occupied }).collect();
            let grid = Grid::from_vec(geom(12, 9), data).unwrap();
            let policy = match policy { 0 => UnknownPolicy::Blocked, 1 => UnknownPolicy::Obstacle, _ => UnknownPolicy::Penalty(2.5) };
            let t = inflate(&grid, radius, policy).unwrap();
            let got: Vec<Passage> = (0..9).flat_map(|y| (0..12).map(move |x| (x, y))).map(|(x, y)| t.passage(x, y)).collect();
            proptest::prop_assert_eq!(got, naive(&grid, radius, policy));
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn the_tight_band_is_the_free_cells_between_the_two_radii(
            cells in proptest::collection::vec(0u8..3, 12 * 9),
            radius in 0.0f64..0.45,
            extra in 0.0f64..0.3,
            policy in 0u8..3,
        ) {
            let data = cells.iter().map(|c| match c { 0 => Cell::Unknown, 1 => Cell::Free, _ => Cell::Occupied }).collect();
            let grid = Grid::from_vec(geom(12, 9), data).unwrap();
            let policy = match policy { 0 => UnknownPolicy::Blocked, 1 => UnknownPolicy::Obstacle, _ => UnknownPolicy::Penalty(2.5) };
            let band = TightBand { radius_m: radius + extra, factor: 3.0 };
            let t = inflate_banded(&grid, radius, Some(band), policy).unwrap();
            let hard = naive(&grid, radius, policy);
            let soft = naive(&grid, radius + extra, policy);
            for (i, (h, s)) in hard.iter().zip(&soft).enumerate() {
                let want = if *h == Passage::Free && *s == Passage::Blocked { Passage::Tight } else { *h };
                let (x, y) = ((i % 12) as i64, (i / 12) as i64);
                proptest::prop_assert_eq!(t.passage(x, y), want, "cell {} {}", x, y);
                proptest::prop_assert_eq!(t.factor(x, y), match want {
                    Passage::Blocked => None,
                    Passage::Free => Some(1.0),
                    Passage::Penalised => Some(2.5),
                    Passage::Tight => Some(3.0),
                });
            }
        }
    }
    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn blocking_discs_after_inflating_equals_inflating_the_marked_grid(
            cells in proptest::collection::vec(0u8..3, 12 * 9),
            extra in proptest::collection::vec((-2i64..14, -2i64..11), 0..6),
            radius in 0.0f64..0.45,
            policy in 0u8..3,
        ) {
            let data = cells.iter().map(|c| match c { 0 => Cell::Unknown, 1 => Cell::Free, _ => Cell::Occupied }).collect();
            let grid = Grid::from_vec(geom(12, 9), data).unwrap();
            let policy = match policy { 0 => UnknownPolicy::Blocked, 1 => UnknownPolicy::Obstacle, _ => UnknownPolicy::Penalty(2.5) };
            let mut marked = grid.clone();
            for &(x, y) in &extra {
                if let Some(c) = marked.get_mut(x, y) {
                    *c = Cell::Occupied;
                }
            }
            let mut t = inflate(&grid, radius, policy).unwrap();
            t.block_discs(&extra, radius).unwrap();
            proptest::prop_assert!(t == inflate(&marked, radius, policy).unwrap());
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let grid = Grid::filled(geom(3, 3), Cell::Free);
        assert_eq!(
            inflate(&grid, -1.0, UnknownPolicy::Blocked),
            Err(PlanningError::InvalidRadius(-1.0))
        );
        assert!(matches!(
            inflate(&grid, 0.1, UnknownPolicy::Penalty(0.5)),
            Err(PlanningError::InvalidPenalty(_))
        ));
        let mut t = inflate(&grid, 0.1, UnknownPolicy::Blocked).unwrap();
        assert!(matches!(
            t.block_discs(&[(1, 1)], f64::NAN),
            Err(PlanningError::InvalidRadius(_))
        ));
    }

    #[test]
    fn outside_is_blocked_and_diagonals_need_both_sides() {
        let mut grid = Grid::filled(geom(3, 3), Cell::Free);
        *grid.get_mut(1, 0).unwrap() = Cell::Occupied;
        let t = inflate(&grid, 0.0, UnknownPolicy::Blocked).unwrap();
        assert!(!t.is_traversable(-1, 0));
        assert!(!t.is_traversable(1, 0));
        assert!(!t.move_allowed((0, 0), (1, 1)));
        assert!(t.move_allowed((0, 1), (1, 2)));
    }
}
