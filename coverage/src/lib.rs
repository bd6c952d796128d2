//! Cairn's coverage path planning: plans that pass a tool of width `W` over every part of a
//! known occupancy map a robot can reach, for one robot or a fleet.
//!
//! The main method is Mannadiar and Rekleitis's (ICRA 2011): a boustrophedon cellular
//! decomposition of the space the robot's centre can reach ([`bcd`]), its Reeb graph, an Euler
//! tour of the graph after the cheapest duplications make every degree even (an exact
//! minimum-weight perfect matching, [`matching`], [`euler`]), lanes `W` apart inside each cell,
//! and transits planned with the core's A* on the inflated map ([`route`]). Baselines: a plain
//! lawnmower over the whole region and spanning-tree coverage. A fleet splits the single-robot
//! path ([`split`]). [`metrics`] rasterises what the tool swept.
//!
//! Pure and deterministic: plain data in, plain data out; no clock, no randomness, no hashing.
//!
//! ```
//! use cairn_core::{Cell, Grid, GridGeometry};
//! use cairn_coverage::{CoverConfig, Method, Planner};
//! let map = Grid::filled(GridGeometry::new(60, 40, 0.05, [0.0, 0.0]), Cell::Free);
//! let cfg = CoverConfig { tool_width: 0.3, robot_radius: 0.1, clearance: 0.0, ..Default::default() };
//! let planner = Planner::new(&map, cfg, &[[0.5, 0.5]]).unwrap();
//! let plan = planner.plan(Method::Boustrophedon).unwrap();
//! let m = planner.metrics(&[&plan.robots[0].points]);
//! assert!(m.swept_fraction > 0.99);
//! ```

pub mod bcd;
pub mod cellsweep;
pub mod euler;
pub mod matching;
pub mod metrics;
pub mod region;
pub mod route;
pub mod split;
mod sweep;

use cairn_core::planning::PlanningError;
use cairn_core::{Cell, Grid, GridGeometry};
use serde::{Deserialize, Serialize};

pub use metrics::Metrics;
pub use region::{Axis, Region};
use route::CellPath;

/// Why a coverage plan was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CoverError {
    /// A configuration value is out of range; the message names the key.
    #[error("invalid coverage configuration: {0}")]
    InvalidConfig(String),
    /// No robot start was given.
    #[error("at least one robot start is needed")]
    NoRobots,
    /// A robot's start lies outside the map (or is not finite).
    #[error("robot {robot}'s start lies outside the map")]
    StartOutside {
        /// Index of the robot.
        robot: usize,
    },
    /// No traversable cell near a robot's start.
    #[error("robot {robot}'s start is blocked and no free cell is within the snap distance")]
    StartBlocked {
        /// Index of the robot.
        robot: usize,
    },
    /// Nothing on the map can be driven.
    #[error("the map has no traversable cell")]
    NothingToCover,
    /// The core's planner refused (e.g. a grid too large).
    #[error(transparent)]
    Planning(#[from] PlanningError),
    /// The matching refused its input.
    #[error(transparent)]
    Matching(#[from] matching::MatchingError),
    /// An invariant of this crate broke; a bug, reported rather than panicking.
    #[error("internal error: {0}")]
    Internal(&'static str),
}

/// Which planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Boustrophedon decomposition, Reeb graph, Euler tour, lanes per cell.
    Boustrophedon,
    /// One lane every tool width over the whole region, A* between runs.
    Lawnmower,
    /// Spanning-tree coverage on blocks of two tool widths.
    SpanningTree,
}

impl Method {
    /// All methods, in the order tables list them.
    pub const ALL: [Method; 3] = [
        Method::Boustrophedon,
        Method::Lawnmower,
        Method::SpanningTree,
    ];

    /// The name used in configs and tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Boustrophedon => "boustrophedon",
            Method::Lawnmower => "lawnmower",
            Method::SpanningTree => "stc",
        }
    }
}

/// How the lane direction is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AxisChoice {
    /// Plan with lanes along y and along x, keep the cheaper (length + `turn_cost_m` per
    /// turn). One choice per map, not per cell.
    Auto,
    /// Lanes along y (the sweep line moves along x).
    X,
    /// Lanes along x.
    Y,
}

/// Coverage settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoverConfig {
    /// Width of the strip the tool sweeps, centred on the robot, metres. Default 0.3.
    pub tool_width: f64,
    /// Robot footprint radius, metres. Default 0.2 (the simulator's vehicle).
    pub robot_radius: f64,
    /// Gap kept between footprint and obstacles, metres; the map is inflated by radius plus
    /// clearance (to the obstacle cells' nearest points, [`CoverConfig::inflation`]). Default
    /// 0.035 (the agents' safety margin).
    pub clearance: f64,
    /// Lane direction. Default `auto`.
    pub axis: AxisChoice,
    /// What a turn costs when choosing the axis, metres of driving. Default 0.5: a 90° turn
    /// at the follower's 1.5 rad/s takes about 1 s, in which it drives 0.5 m at 0.5 m/s.
    pub turn_cost_m: f64,
    /// A start on a blocked cell moves to the nearest traversable cell within this, metres.
    /// Default 0.5.
    pub start_snap_m: f64,
    /// Lanes lie on cell centres, a whole number of cells apart, so on a map whose cells are
    /// coarse against the tool (Moving AI maps at 0.2 m, a 0.3 m tool: lanes 0.2 m apart) the
    /// planner splits each cell into up to this many per side, the fewest that bring the lane
    /// spacing within 5 % of the tool width, as long as the grid stays within
    /// [`MAX_REFINED_CELLS`]. 1 plans on the map's own cells. Default 4.
    pub refine_max: u32,
}

/// The largest grid refinement makes, cells.
pub const MAX_REFINED_CELLS: usize = 1 << 22;

impl Default for CoverConfig {
    fn default() -> Self {
        Self {
            tool_width: 0.3,
            robot_radius: 0.2,
            clearance: 0.035,
            axis: AxisChoice::Auto,
            turn_cost_m: 0.5,
            start_snap_m: 0.5,
            refine_max: 4,
        }
    }
}

impl CoverConfig {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), CoverError> {
        let bad = |k: &str, v: f64| CoverError::InvalidConfig(format!("{k} = {v}"));
        if !(self.tool_width.is_finite() && self.tool_width > 0.0) {
            return Err(bad("tool_width must be > 0, got", self.tool_width));
        }
        for (k, v) in [
            ("robot_radius", self.robot_radius),
            ("clearance", self.clearance),
            ("turn_cost_m", self.turn_cost_m),
            ("start_snap_m", self.start_snap_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(&format!("{k} must be finite and >= 0, got"), v));
            }
        }
        if !(1..=16).contains(&self.refine_max) {
            return Err(CoverError::InvalidConfig(format!(
                "refine_max must be in 1..=16, got {}",
                self.refine_max
            )));
        }
        Ok(())
    }

    /// The inflation radius on a grid of `resolution` metres, between cell centres: radius plus
    /// clearance plus a cell's diagonal. Plans run through free cells, and a point anywhere in
    /// a free cell then keeps radius plus clearance from the nearest *point* of every occupied
    /// cell (what the agents' safety envelope measures): half a diagonal from the point to its
    /// cell's centre, half from the obstacle's centre to its edge.
    pub fn inflation(&self, resolution: f64) -> f64 {
        self.robot_radius + self.clearance + resolution * std::f64::consts::SQRT_2
    }

    /// How many planning cells per map cell side for a map of `cells` cells of `resolution`
    /// metres (see [`CoverConfig::refine_max`]).
    pub fn refinement(&self, resolution: f64, cells: usize) -> u32 {
        let spacing = |k: u32| {
            let r = resolution / f64::from(k);
            (self.tool_width / r + 1e-9).floor().max(1.0) * r
        };
        let mut best = 1;
        for k in 1..=self.refine_max {
            if cells.saturating_mul((k * k) as usize) > MAX_REFINED_CELLS && k > 1 {
                break;
            }
            if spacing(k) > spacing(best) + 1e-12 {
                best = k;
            }
            if spacing(k) >= 0.95 * self.tool_width {
                break;
            }
        }
        best
    }
}

/// `grid` with every cell split into `k × k` cells of the same class.
pub fn refine(grid: &Grid<Cell>, k: u32) -> Grid<Cell> {
    if k <= 1 {
        return grid.clone();
    }
    let g = grid.geometry();
    let geo = GridGeometry::new(
        g.width * k,
        g.height * k,
        g.resolution / f64::from(k),
        g.origin,
    );
    let (w, k) = (geo.width as usize, k as usize);
    let mut data = Vec::with_capacity(geo.len());
    for y in 0..geo.height as usize {
        let row = &grid.data()[(y / k) * g.width as usize..][..g.width as usize];
        data.extend((0..w).map(|x| row[x / k]));
    }
    Grid::from_vec(geo, data).unwrap_or_else(|| grid.clone())
}

/// One robot's plan in world metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotPlan {
    /// Waypoints, map frame, metres.
    pub points: Vec<[f64; 2]>,
    /// Per segment: coverage work (`true`) or transit.
    pub sweep: Vec<bool>,
    /// Length, metres.
    pub length_m: f64,
}

/// A decomposition cell in the map's frame: runs of cells, `[line, from, to]` (both ends
/// included), along grid columns (`[x, y0, y1]`) for [`Axis::X`] or rows (`[y, x0, x1]`) for
/// [`Axis::Y`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellRuns {
    /// The runs.
    pub runs: Vec<[i64; 3]>,
}

/// A coverage plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoveragePlan {
    /// The planner.
    pub method: Method,
    /// The sweep axis it used.
    pub axis: Axis,
    /// The single-robot plan from the first robot's start.
    pub single: RobotPlan,
    /// Per robot (in start order), its piece of the single plan with its approach.
    pub robots: Vec<RobotPlan>,
    /// Boustrophedon only: the decomposition's cells.
    pub cells: Vec<CellRuns>,
    /// Boustrophedon only: cells in the order they are swept.
    pub order: Vec<usize>,
    /// Boustrophedon only: Reeb-graph vertices, odd-degree vertices, edges duplicated.
    pub graph: [usize; 3],
}

impl CoveragePlan {
    /// The longest robot plan, metres.
    pub fn makespan_m(&self) -> f64 {
        self.robots.iter().map(|r| r.length_m).fold(0.0, f64::max)
    }
}

/// The map prepared for planning: inflated, with its reachable region.
#[derive(Debug, Clone)]
pub struct Planner {
    config: CoverConfig,
    region: Region,
}

fn to_world(g: &GridGeometry, path: &CellPath) -> RobotPlan {
    let points: Vec<[f64; 2]> = path
        .cells
        .iter()
        .map(|&(x, y)| g.cell_center(x, y))
        .collect();
    RobotPlan {
        length_m: metrics::length(&points),
        points,
        sweep: path.sweep.clone(),
    }
}

impl Planner {
    /// Prepares `grid` (occupied and unknown cells are obstacles) for robots starting at
    /// `starts` (world metres, at least one). The region covered is the first robot's; a robot
    /// that cannot reach it gets an empty plan.
    pub fn new(
        grid: &Grid<Cell>,
        config: CoverConfig,
        starts: &[[f64; 2]],
    ) -> Result<Self, CoverError> {
        config.validate()?;
        if starts.is_empty() {
            return Err(CoverError::NoRobots);
        }
        let k = config.refinement(grid.resolution(), grid.data().len());
        let fine;
        let grid = if k > 1 {
            fine = refine(grid, k);
            &fine
        } else {
            grid
        };
        let region = Region::new(
            grid,
            config.inflation(grid.resolution()),
            config.tool_width,
            starts,
            config.start_snap_m,
        )?;
        Ok(Self { config, region })
    }

    /// The inflated map, reachable region and tool-reachable area.
    pub fn region(&self) -> &Region {
        &self.region
    }

    /// The settings.
    pub fn config(&self) -> &CoverConfig {
        &self.config
    }

    /// Lane spacing in cells: the most whole cells that fit in a tool width (at least one).
    pub fn step(&self) -> i64 {
        let res = self.region.trav.geometry().resolution;
        ((self.config.tool_width / res + 1e-9).floor() as i64).max(1)
    }

    /// The figures of `paths` (world metres) against this map's tool-reachable area.
    pub fn metrics(&self, paths: &[&[[f64; 2]]]) -> Metrics {
        metrics::evaluate(&self.region.tool_area, paths, self.config.tool_width)
    }

    /// Plans with `method` and splits the plan among the robots.
    pub fn plan(&self, method: Method) -> Result<CoveragePlan, CoverError> {
        let axes: &[Axis] = match (method, self.config.axis) {
            (Method::SpanningTree, _) | (_, AxisChoice::X) => &[Axis::X],
            (_, AxisChoice::Y) => &[Axis::Y],
            (_, AxisChoice::Auto) => &[Axis::X, Axis::Y],
        };
        let g = *self.region.trav.geometry();
        let step = self.step();
        let tol = (step as f64 / 4.0).max(0.5);
        let mut best: Option<(f64, CoveragePlan, CellPath)> = None;
        for &axis in axes {
            let frame = region::Frame::new(
                axis,
                &self.region.trav,
                &self.region.reachable,
                &self.region.tool_area,
            )?;
            let start = frame.from_map(self.region.starts[0]);
            let (path, cells, order, graph) = match method {
                Method::Boustrophedon => {
                    let radius = self.config.tool_width / 2.0 / g.resolution;
                    let p = cellsweep::boustrophedon(&frame, start, step, radius, tol)?;
                    let cells = p
                        .cells
                        .iter()
                        .map(|c| CellRuns {
                            runs: c
                                .cols
                                .iter()
                                .enumerate()
                                .flat_map(|(i, col)| {
                                    col.iter().map(move |s| [c.x0 + i as i64, s.0, s.1])
                                })
                                .collect(),
                        })
                        .collect();
                    let mut degree = vec![0usize; p.decomposition.vertices.len()];
                    for c in &p.cells {
                        degree[c.left] += 1;
                        degree[c.right] += 1;
                    }
                    let odd = degree.iter().filter(|&&k| k % 2 == 1).count();
                    let vertices = degree.iter().filter(|&&k| k > 0).count();
                    let graph = [vertices, odd, p.tour.duplicated.len()];
                    (p.path, cells, p.order, graph)
                }
                Method::Lawnmower => (
                    sweep::lawnmower(&frame, start, step)?,
                    Vec::new(),
                    Vec::new(),
                    [0; 3],
                ),
                Method::SpanningTree => (
                    sweep::spanning_tree(&frame, start, step)?,
                    Vec::new(),
                    Vec::new(),
                    [0; 3],
                ),
            };
            let map_path = CellPath {
                cells: path.cells.iter().map(|&c| frame.to_map(c)).collect(),
                sweep: path.sweep,
            };
            let single = to_world(&g, &map_path);
            let cost =
                single.length_m + self.config.turn_cost_m * metrics::turns(&single.points) as f64;
            if best.as_ref().is_none_or(|b| cost < b.0) {
                let plan = CoveragePlan {
                    method,
                    axis,
                    single,
                    robots: Vec::new(),
                    cells,
                    order,
                    graph,
                };
                best = Some((cost, plan, map_path));
            }
        }
        let (_, mut plan, map_path) = best.ok_or(CoverError::Internal("no axis"))?;
        let pieces = split::split(&self.region.trav, &map_path, &self.region.starts)?;
        plan.robots = pieces.iter().map(|p| to_world(&g, p)).collect();
        Ok(plan)
    }
}
