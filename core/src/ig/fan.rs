//! [`information_gain`](super::information_gain) from a cell's centre, with the beams traced
//! once for every viewpoint.
//!
//! From the centre of a cell, with the sensor facing +x, the cells each beam crosses are the same
//! offsets wherever the cell is. [`BeamFan`] traces them once ([`crate::raycast::traverse`] from
//! `(0.5, 0.5)`) and stores them as a prefix tree in depth-first order: beams leave the
//! viewpoint's cell together and part a few cells out (at 1° apart, after about 57 cells), so a
//! shared stretch is one node. A node is reached when every node above it was reached and none
//! of them stopped the beam, which is the per-beam rule: so one pass over the nodes, skipping
//! the subtree under a stopping cell, gives the gain beam by beam would.
//!
//! Chosen over tracing each viewpoint's beams by measurement, see `docs/tuning.md#beam-fan`.

use super::{IgError, IgScratch, SensorSpec, Tally};
use crate::grid::Grid;
use crate::raycast::traverse;

/// A sensor's beams from a cell's centre, heading +x, as a prefix tree of cell offsets.
#[derive(Debug, Clone)]
pub struct BeamFan {
    sensor: SensorSpec,
    resolution: f64,
    /// Offset of each node from the viewpoint's cell, depth-first.
    dx: Vec<i16>,
    dy: Vec<i16>,
    /// Index just past each node's subtree.
    skip: Vec<u32>,
    /// Largest `|dx|` or `|dy|` of any node.
    radius: i64,
    /// Row-major offset of each node on a grid `width` cells wide.
    width: usize,
    linear: Vec<isize>,
}

impl BeamFan {
    /// Traces `sensor`'s beams on a grid of `resolution` metres. `skip_shadowed` is not
    /// supported: it decides from where whole beams end, which the tree does not keep.
    pub fn new(sensor: &SensorSpec, resolution: f64) -> Result<Self, IgError> {
        sensor.validate()?;
        if sensor.skip_shadowed {
            return Err(IgError::InvalidSensor(
                "skip_shadowed is not supported by a beam fan",
            ));
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(IgError::InvalidSensor(
                "resolution must be finite and positive",
            ));
        }
        let reach = sensor.max_range / resolution;
        // Beyond this an offset would not fit the tree's i16 (a 1.6 km beam at 5 cm).
        if reach >= f64::from(i16::MAX) - 2.0 {
            return Err(IgError::InvalidSensor("max_range is too many cells long"));
        }
        // The tree while it is built: each node's offset and children.
        let mut nodes: Vec<((i16, i16), Vec<u32>)> = vec![((0, 0), Vec::new())];
        for k in 0..sensor.beams {
            let a = sensor.bearing(k);
            let mut at = 0u32;
            let mut first = true;
            traverse(
                [0.5, 0.5],
                [0.5 + reach * a.cos(), 0.5 + reach * a.sin()],
                |x, y| {
                    // Every beam starts in the viewpoint's cell, the root.
                    if std::mem::take(&mut first) {
                        return true;
                    }
                    let off = (x as i16, y as i16);
                    let found = nodes[at as usize]
                        .1
                        .iter()
                        .copied()
                        .find(|&c| nodes[c as usize].0 == off);
                    at = match found {
                        Some(c) => c,
                        None => {
                            let c = nodes.len() as u32;
                            nodes.push((off, Vec::new()));
                            nodes[at as usize].1.push(c);
                            c
                        }
                    };
                    true
                },
            );
        }
        // Depth-first order, children in the order the beams made them.
        let n = nodes.len();
        let (mut dx, mut dy, mut skip) =
            (Vec::with_capacity(n), Vec::with_capacity(n), vec![0u32; n]);
        // (node, its place in the output); a node's skip is set once its subtree is written.
        let mut stack: Vec<(u32, usize, bool)> = vec![(0, 0, false)];
        while let Some((node, place, closing)) = stack.pop() {
            if closing {
                skip[place] = dx.len() as u32;
                continue;
            }
            let place = dx.len();
            let ((x, y), children) = &nodes[node as usize];
            dx.push(*x);
            dy.push(*y);
            stack.push((node, place, true));
            for &c in children.iter().rev() {
                stack.push((c, 0, false));
            }
        }
        let radius = dx
            .iter()
            .chain(&dy)
            .map(|v| i64::from(v.unsigned_abs()))
            .max()
            .unwrap_or(0);
        Ok(Self {
            sensor: *sensor,
            resolution,
            dx,
            dy,
            skip,
            radius,
            width: 0,
            linear: Vec::new(),
        })
    }

    /// Whether the fan was traced for `sensor` on cells of `resolution` metres.
    pub fn fits(&self, sensor: &SensorSpec, resolution: f64) -> bool {
        self.sensor == *sensor && self.resolution == resolution
    }

    /// Nodes in the tree (cells, counting a cell once per set of beams through it).
    pub fn nodes(&self) -> usize {
        self.dx.len()
    }

    /// Prepares the fast path for grids `width` cells wide; a fan used on another width takes
    /// the bounds-checked path.
    pub fn set_width(&mut self, width: u32) {
        let w = width as usize;
        if self.width == w && self.linear.len() == self.dx.len() {
            return;
        }
        self.width = w;
        self.linear = self
            .dx
            .iter()
            .zip(&self.dy)
            .map(|(&x, &y)| isize::from(y) * w as isize + isize::from(x))
            .collect();
    }

    /// Expected information gain, bits, of the sensor at the centre of cell `(cx, cy)` facing
    /// +x on `logodds`: [`super::information_gain`]'s model (each cell once, a beam ends in the
    /// first probably-occupied cell or at the grid's edge).
    pub fn gain(
        &self,
        logodds: &Grid<f32>,
        cell: (i64, i64),
        scratch: &mut IgScratch,
    ) -> Result<f64, IgError> {
        let g = logodds.geometry();
        let (cx, cy) = cell;
        if !g.contains(cx, cy) {
            return Err(IgError::ViewpointOutside(
                g.cell_center(cx, cy)[0],
                g.cell_center(cx, cy)[1],
            ));
        }
        if self.resolution != g.resolution {
            return Err(IgError::InvalidSensor(
                "the beam fan was traced for another resolution",
            ));
        }
        scratch.begin(g.len(), 0);
        let mut tally = Tally::new(scratch.epoch, self.sensor.occupied_prob);
        let stamps = &mut scratch.stamps[..g.len()];
        let data = logodds.data();
        let (w, h) = (i64::from(g.width), i64::from(g.height));
        let base = (cy * w + cx) as isize;
        let n = self.dx.len();
        let inside =
            cx >= self.radius && cy >= self.radius && cx + self.radius < w && cy + self.radius < h;
        let mut k = 0;
        if inside && self.width == g.width as usize && self.linear.len() == n {
            // The whole fan lies on the grid: no bounds to check.
            while k < n {
                let i = (base + self.linear[k]) as usize;
                k = if tally.visit(data, stamps, i) {
                    k + 1
                } else {
                    self.skip[k] as usize
                };
            }
        } else {
            while k < n {
                let (x, y) = (cx + i64::from(self.dx[k]), cy + i64::from(self.dy[k]));
                let go_on = x >= 0
                    && y >= 0
                    && x < w
                    && y < h
                    && tally.visit(data, stamps, (y * w + x) as usize);
                k = if go_on { k + 1 } else { self.skip[k] as usize };
            }
        }
        Ok(tally.total)
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::grid::GridGeometry;

    /// The definition: every beam traced on its own from the cell's centre, a set of the cells.
    fn per_beam(map: &Grid<f32>, cell: (i64, i64), s: &SensorSpec) -> f64 {
        super::super::tests::traced(map, [0.5, 0.5], 0.0, cell, s)
    }

    fn spec(beams: u32, fov: f64, range: f64) -> SensorSpec {
        SensorSpec {
            beams,
            fov,
            max_range: range,
            occupied_prob: 0.65,
            skip_shadowed: false,
        }
    }

    fn geom(w: u32, h: u32) -> GridGeometry {
        GridGeometry::new(w, h, 0.05, [-1.0, 2.0])
    }

    #[test]
    fn shares_the_stretch_beams_have_in_common() {
        let s = spec(360, std::f64::consts::TAU, 8.0);
        let fan = BeamFan::new(&s, 0.05).unwrap();
        let mut cells = 0;
        for k in 0..s.beams {
            let a = s.bearing(k);
            traverse(
                [0.5, 0.5],
                [0.5 + 160.0 * a.cos(), 0.5 + 160.0 * a.sin()],
                |_, _| {
                    cells += 1;
                    true
                },
            );
        }
        // Every beam's cells are in the tree, shared ones once.
        assert!(fan.nodes() < cells, "{} of {cells}", fan.nodes());
        assert!(fan.nodes() > cells / 2, "{} of {cells}", fan.nodes());
    }

    #[test]
    fn refuses_what_it_cannot_do() {
        let mut s = spec(8, 1.0, 2.0);
        s.skip_shadowed = true;
        assert!(BeamFan::new(&s, 0.05).is_err());
        assert!(BeamFan::new(&spec(8, 1.0, 2.0), 0.0).is_err());
        assert!(BeamFan::new(&spec(8, 1.0, 5000.0), 0.05).is_err());
        let fan = BeamFan::new(&spec(8, 1.0, 2.0), 0.05).unwrap();
        let map = Grid::filled(geom(10, 10), 0.0f32);
        let mut scratch = IgScratch::new();
        assert!(fan.gain(&map, (10, 3), &mut scratch).is_err());
        assert!(fan.gain(&map, (-1, 3), &mut scratch).is_err());
        let coarse = Grid::filled(
            GridGeometry {
                resolution: 0.1,
                ..geom(10, 10)
            },
            0.0f32,
        );
        assert!(fan.gain(&coarse, (3, 3), &mut scratch).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// On random maps (walls, free and unknown cells), at random cells near and far from the
        /// edges, on both paths (width prepared or not), the fan gives what tracing each beam
        /// gives.
        #[test]
        fn equals_tracing_each_beam(
            w in 8u32..90,
            h in 8u32..90,
            seed in any::<u64>(),
            beams in 1u32..400,
            range in 0.05f64..3.0,
            full in any::<bool>(),
            fov in 0.1f64..6.0,
            cells in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0), 1..6),
            prepare in any::<bool>(),
        ) {
            let mut map = Grid::filled(geom(w, h), 0.0f32);
            let mut state = seed | 1;
            for v in map.data_mut() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                *v = match state % 10 {
                    0 => 3.0,
                    1..=5 => -2.0,
                    6 => -0.4,
                    _ => 0.0,
                };
            }
            let s = spec(beams, if full { std::f64::consts::TAU } else { fov }, range);
            let mut fan = BeamFan::new(&s, 0.05).unwrap();
            if prepare {
                fan.set_width(w);
            }
            let mut scratch = IgScratch::new();
            for (fx, fy) in cells {
                let c = ((fx * f64::from(w)) as i64, (fy * f64::from(h)) as i64);
                let got = fan.gain(&map, c, &mut scratch).unwrap();
                let want = per_beam(&map, c, &s);
                prop_assert!((got - want).abs() <= 1e-9 * want.max(1.0), "{got} vs {want} at {c:?}");
            }
        }
    }

    #[test]
    fn matches_the_general_model_from_a_cell_centre() {
        // A room with a door, far from the edges: the fast path. From a cell's centre, the
        // general per-beam function sees the same cells up to how its end points round.
        let mut map = Grid::filled(geom(400, 400), 0.0f32);
        for y in 100..300 {
            for x in 100..300 {
                let wall = x == 100 || x == 299 || y == 100 || y == 299;
                let door = x == 299 && (190..210).contains(&y);
                *map.get_mut(x, y).unwrap() = if wall && !door { 4.0 } else { -3.0 };
            }
        }
        let s = spec(360, std::f64::consts::TAU, 8.0);
        let mut fan = BeamFan::new(&s, 0.05).unwrap();
        fan.set_width(400);
        let mut scratch = IgScratch::new();
        for c in [(150, 150), (290, 200), (200, 120)] {
            let got = fan.gain(&map, c, &mut scratch).unwrap();
            let want = per_beam(&map, c, &s);
            assert!((got - want).abs() <= 1e-9 * want, "{got} vs {want}");
            let centre = map.geometry().cell_center(c.0, c.1);
            let general =
                super::super::information_gain(&map, [centre[0], centre[1], 0.0], &s, &mut scratch)
                    .unwrap();
            assert!(
                (got - general).abs() <= 0.01 * general,
                "{got} vs {general}"
            );
        }
    }
}
