//! Inflation of obstacles by the robot radius into a traversability map.

use super::PlanningError;
use crate::grid::{Cell, CellRect, Grid, GridGeometry};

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
    let stamp = Stamp::new(grid.resolution(), radius_m, band, policy)?;
    let mut t = Traversability::blank(*grid.geometry(), stamp.unknown_factor)?;
    if let Some(b) = band {
        t.set_tight_factor(b.factor)?;
    }
    let all = CellRect {
        x0: 0,
        y0: 0,
        x1: i64::from(grid.width()),
        y1: i64::from(grid.height()),
    };
    stamp.classes(&mut t, grid, all);
    stamp.discs(&mut t, grid, all);
    Ok(t)
}

/// Brings `trav`, [`inflate_banded`] of an earlier version of `grid` with the same `radius_m`,
/// `band` and `policy`, up to date with `grid`, where the two versions differ only in cells
/// inside `changed`: afterwards `trav` is exactly `inflate_banded(grid, radius_m, band,
/// policy)`. The work is proportional to the changed area (plus the band's reach around it),
/// not to the grid.
///
/// A cell's passage depends only on its own class and on the obstacles within the band's
/// radius `r` (cells) of it. So only cells within `r` of a change can differ; they are reset to
/// their class, and the discs of every obstacle within `2r` of a change are stamped again.
/// Stamps reaching beyond the reset cells come from unchanged obstacles whose discs are there
/// already, and stamping is a union, so they change nothing.
///
/// Errors as [`inflate_banded`], and with [`PlanningError::GeometryMismatch`] when `trav` is
/// not on `grid`'s geometry.
pub fn reinflate_banded(
    trav: &mut Traversability,
    grid: &Grid<Cell>,
    changed: &[CellRect],
    radius_m: f64,
    band: Option<TightBand>,
    policy: UnknownPolicy,
) -> Result<(), PlanningError> {
    let stamp = Stamp::new(grid.resolution(), radius_m, band, policy)?;
    if trav.geometry() != grid.geometry() {
        return Err(PlanningError::GeometryMismatch);
    }
    let all = CellRect {
        x0: 0,
        y0: 0,
        x1: i64::from(grid.width()),
        y1: i64::from(grid.height()),
    };
    let reach = stamp.reach();
    // All resets before any stamp: a stamp must not be wiped by a later rectangle's reset.
    for r in changed {
        stamp.classes(trav, grid, r.expanded(reach).intersection(&all));
    }
    for r in changed {
        stamp.discs(trav, grid, r.expanded(2 * reach).intersection(&all));
    }
    Ok(())
}

/// What inflation stamps: the validated parameters of one [`inflate_banded`].
struct Stamp {
    unknown_factor: f64,
    unknown_passage: Passage,
    unknown_inflates: bool,
    spans: Vec<(i64, i64)>,
    band_spans: Option<Vec<(i64, i64)>>,
    /// No disc reaches beyond its own cell.
    trivial: bool,
}

impl Stamp {
    fn new(
        resolution: f64,
        radius_m: f64,
        band: Option<TightBand>,
        policy: UnknownPolicy,
    ) -> Result<Self, PlanningError> {
        if !(radius_m.is_finite() && radius_m >= 0.0) {
            return Err(PlanningError::InvalidRadius(radius_m));
        }
        if let Some(b) = band
            && !(b.radius_m.is_finite() && b.radius_m >= radius_m)
        {
            return Err(PlanningError::InvalidRadius(b.radius_m));
        }
        let unknown_factor = match policy {
            UnknownPolicy::Penalty(f) => {
                if !(f.is_finite() && f >= 1.0) {
                    return Err(PlanningError::InvalidPenalty(f));
                }
                f
            }
            _ => 1.0,
        };
        let spans = disc_spans(radius_m, resolution);
        let band_spans = band.map(|b| disc_spans(b.radius_m, resolution));
        let trivial = |s: &[(i64, i64)]| s.len() <= 1 && s.first().is_none_or(|s| s.1 == 0);
        Ok(Self {
            unknown_factor,
            unknown_passage: match policy {
                UnknownPolicy::Penalty(_) => Passage::Penalised,
                _ => Passage::Blocked,
            },
            unknown_inflates: policy == UnknownPolicy::Obstacle,
            trivial: trivial(&spans) && band_spans.as_deref().is_none_or(trivial),
            spans,
            band_spans,
        })
    }

    /// How far (cells, on either axis) a stamped disc reaches from its centre.
    fn reach(&self) -> i64 {
        if self.trivial {
            return 0;
        }
        let outer = self.band_spans.as_deref().unwrap_or(&self.spans);
        outer.len() as i64 / 2
    }

    fn inflating(&self, c: Cell) -> bool {
        c == Cell::Occupied || (self.unknown_inflates && c == Cell::Unknown)
    }

    /// Sets the cells of `rect` (inside the grid) to their own class's passage.
    fn classes(&self, t: &mut Traversability, grid: &Grid<Cell>, rect: CellRect) {
        if rect.is_empty() {
            return;
        }
        let w = grid.width() as usize;
        let data = grid.data();
        let (x0, x1) = (rect.x0 as usize, rect.x1 as usize);
        for y in rect.y0 as usize..rect.y1 as usize {
            let base = (y + 1) * t.stride + 1;
            for (x, c) in data[y * w + x0..y * w + x1].iter().enumerate() {
                t.cells[base + x0 + x] = match c {
                    Cell::Free => Passage::Free as u8,
                    Cell::Unknown => self.unknown_passage as u8,
                    Cell::Occupied => Passage::Blocked as u8,
                };
            }
        }
    }

    /// Stamps the discs (and band) of the obstacles in `rect` (inside the grid).
    fn discs(&self, t: &mut Traversability, grid: &Grid<Cell>, rect: CellRect) {
        if self.trivial || rect.is_empty() {
            // Radius below one cell: only the obstacles themselves block, as their classes
            // say (an unknown cell that inflates is blocked by its class already).
            return;
        }
        let w = grid.width() as usize;
        let h = grid.height() as usize;
        let data = grid.data();
        // Stamping a disc only around obstacle cells with a non-obstacle 4-neighbour covers
        // every cell any obstacle covers: the obstacle nearest a covered cell always has a
        // 4-neighbour closer to that cell, which is therefore not an obstacle. This skips wall
        // interiors and, under `Obstacle`, the bulk of unknown space.
        let at = |x: usize, y: usize| data[y * w + x];
        for y in rect.y0 as usize..rect.y1 as usize {
            for x in rect.x0 as usize..rect.x1 as usize {
                if !self.inflating(at(x, y)) {
                    continue;
                }
                let boundary = (x > 0 && !self.inflating(at(x - 1, y)))
                    || (x + 1 < w && !self.inflating(at(x + 1, y)))
                    || (y > 0 && !self.inflating(at(x, y - 1)))
                    || (y + 1 < h && !self.inflating(at(x, y + 1)));
                if !boundary {
                    // Interior obstacles are blocked by their own class already.
                    continue;
                }
                match &self.band_spans {
                    Some(b) => t.fill_banded(x as i64, y as i64, &self.spans, b),
                    None => t.fill_disc(x as i64, y as i64, &self.spans),
                }
            }
        }
    }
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

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(128))]
        #[test]
        fn reinflating_the_changed_rectangles_equals_inflating_afresh(
            before in proptest::collection::vec(0u8..3, 24 * 17),
            edits in proptest::collection::vec(
                ((0i64..24, 0i64..17, 1i64..7, 1i64..7), proptest::collection::vec(0u8..3, 36)),
                0..4,
            ),
            radius in 0.0f64..0.45,
            extra in 0.0f64..0.3,
            banded in proptest::bool::ANY,
            policy in 0u8..3,
        ) {
            let cell = |c: &u8| match c { 0 => Cell::Unknown, 1 => Cell::Free, _ => Cell::Occupied };
            let old = Grid::from_vec(geom(24, 17), before.iter().map(cell).collect()).unwrap();
            let policy = match policy { 0 => UnknownPolicy::Blocked, 1 => UnknownPolicy::Obstacle, _ => UnknownPolicy::Penalty(2.5) };
            let band = banded.then_some(TightBand { radius_m: radius + extra, factor: 3.0 });
            // Each edit rewrites the cells of one rectangle (it may reach past the grid's edge:
            // the rectangles handed over are not clipped either).
            let mut new = old.clone();
            let mut changed = Vec::new();
            for ((x0, y0, w, h), cells) in &edits {
                let rect = CellRect { x0: *x0, y0: *y0, x1: x0 + w, y1: y0 + h };
                for (k, (x, y)) in (rect.y0..rect.y1)
                    .flat_map(|y| (rect.x0..rect.x1).map(move |x| (x, y)))
                    .enumerate()
                {
                    if let Some(c) = new.get_mut(x, y) {
                        *c = cell(&cells[k % cells.len()]);
                    }
                }
                changed.push(rect);
            }
            let mut t = inflate_banded(&old, radius, band, policy).unwrap();
            reinflate_banded(&mut t, &new, &changed, radius, band, policy).unwrap();
            proptest::prop_assert!(t == inflate_banded(&new, radius, band, policy).unwrap());
        }
    }

    #[test]
    fn reinflating_refuses_another_grid() {
        let grid = Grid::filled(geom(3, 3), Cell::Free);
        let mut t = inflate(&grid, 0.1, UnknownPolicy::Blocked).unwrap();
        let other = Grid::filled(geom(4, 3), Cell::Free);
        assert_eq!(
            reinflate_banded(&mut t, &other, &[], 0.1, None, UnknownPolicy::Blocked),
            Err(PlanningError::GeometryMismatch)
        );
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
