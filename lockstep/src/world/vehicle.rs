//! Differential-drive vehicles: limits on commands and the disc footprint's collision tests.

use cairn_core::{Cell, Grid, GridGeometry};
use serde::Deserialize;

use cairn_core::geom::VelocityCommand;

/// Shape and limits of every robot in the world (the fleet is homogeneous).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleConfig {
    /// Footprint radius, metres. Default 0.2.
    pub radius: f64,
    /// Distance between the two drive wheels, metres (the `b` of the odometry model). Default 0.3.
    pub wheel_base: f64,
    /// Largest forward or backward speed, m/s. Default 1.0.
    pub max_v: f64,
    /// Largest yaw rate, rad/s. Default 2.0.
    pub max_w: f64,
    /// Largest change of forward speed, m/s². Default 2.0.
    pub max_accel_v: f64,
    /// Largest change of yaw rate, rad/s². Default 6.0.
    pub max_accel_w: f64,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        Self {
            radius: 0.2,
            wheel_base: 0.3,
            max_v: 1.0,
            max_w: 2.0,
            max_accel_v: 2.0,
            max_accel_w: 6.0,
        }
    }
}

impl VehicleConfig {
    /// The velocity actually driven during a step of `dt` seconds when `cmd` is asked for while
    /// driving at `current`: the command is clamped to the speed limits, then the change from
    /// `current` to the acceleration limits (`max_accel · dt`). Non-finite commands mean stop.
    ///
    /// The new velocity is held constant over the whole step, which is what makes the step's
    /// motion one exact arc.
    pub fn limit(
        &self,
        current: VelocityCommand,
        cmd: VelocityCommand,
        dt: f64,
    ) -> VelocityCommand {
        let want_v = if cmd.v.is_finite() {
            cmd.v.clamp(-self.max_v, self.max_v)
        } else {
            0.0
        };
        let want_w = if cmd.w.is_finite() {
            cmd.w.clamp(-self.max_w, self.max_w)
        } else {
            0.0
        };
        let dv = self.max_accel_v * dt;
        let dw = self.max_accel_w * dt;
        VelocityCommand {
            v: current.v + (want_v - current.v).clamp(-dv, dv),
            w: current.w + (want_w - current.w).clamp(-dw, dw),
        }
    }

    /// Checks that every field is finite and positive.
    pub(crate) fn validate(&self) -> Result<(), String> {
        let fields = [
            ("radius", self.radius),
            ("wheel_base", self.wheel_base),
            ("max_v", self.max_v),
            ("max_w", self.max_w),
            ("max_accel_v", self.max_accel_v),
            ("max_accel_w", self.max_accel_w),
        ];
        for (name, value) in fields {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!(
                    "vehicle.{name} must be finite and > 0 (got {value})"
                ));
            }
        }
        Ok(())
    }
}

/// Which cells stop bodies and beams: occupied and unknown cells (and, implicitly, everything
/// outside the grid).
#[derive(Debug, Clone)]
pub(crate) struct Blocked {
    geometry: GridGeometry,
    cells: Vec<bool>,
}

impl Blocked {
    pub(crate) fn new(map: &Grid<Cell>) -> Self {
        Self {
            geometry: *map.geometry(),
            cells: map.data().iter().map(|c| *c != Cell::Free).collect(),
        }
    }

    pub(crate) fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Whether cell `(x, y)` blocks; cells outside the grid always do.
    #[inline]
    pub(crate) fn at(&self, x: i64, y: i64) -> bool {
        match self.geometry.index(x, y) {
            Some(i) => self.cells[i],
            None => true,
        }
    }

    /// Whether the in-grid cell with row-major index `i` blocks.
    #[inline]
    pub(crate) fn cell(&self, i: usize) -> bool {
        self.cells[i]
    }

    /// Whether a disc of radius `r` (metres) centred at world `(cx, cy)` overlaps the interior of
    /// any blocking cell. Touching a cell's edge is not an overlap, so a body stopped at contact
    /// is in a legal position.
    pub(crate) fn disc_hits(&self, cx: f64, cy: f64, r: f64) -> bool {
        let res = self.geometry.resolution;
        let [gx, gy] = self.geometry.world_to_grid(cx, cy);
        let rg = r / res;
        let r2 = rg * rg;
        let x0 = (gx - rg).floor() as i64;
        let x1 = (gx + rg).floor() as i64;
        let y0 = (gy - rg).floor() as i64;
        let y1 = (gy + rg).floor() as i64;
        for y in y0..=y1 {
            // Distance from the centre to the cell's row band (0 inside it).
            let dy = (y as f64 - gy).max(0.0).max(gy - (y + 1) as f64);
            let dy2 = dy * dy;
            if dy2 >= r2 {
                continue;
            }
            for x in x0..=x1 {
                if !self.at(x, y) {
                    continue;
                }
                let dx = (x as f64 - gx).max(0.0).max(gx - (x + 1) as f64);
                if dx * dx + dy2 < r2 {
                    return true;
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn room() -> Grid<Cell> {
        // 10×10 cells of 0.1 m, a ring of walls around free space.
        let g = GridGeometry::new(10, 10, 0.1, [0.0, 0.0]);
        let mut grid = Grid::filled(g, Cell::Free);
        for i in 0..10 {
            for (x, y) in [(i, 0), (i, 9), (0, i), (9, i)] {
                if let Some(c) = grid.get_mut(x, y) {
                    *c = Cell::Occupied;
                }
            }
        }
        grid
    }

    #[test]
    fn disc_touching_a_wall_is_legal_overlapping_is_not() {
        let b = Blocked::new(&room());
        assert!(!b.disc_hits(0.5, 0.5, 0.3));
        // Wall interior starts at x = 0.1; a disc of radius 0.2 at x = 0.3 touches it.
        assert!(!b.disc_hits(0.301, 0.5, 0.2));
        assert!(b.disc_hits(0.29, 0.5, 0.2));
        // Corner of a lone obstacle cell spanning [0.5, 0.6]²: the nearest point is (0.6, 0.6).
        let g = GridGeometry::new(10, 10, 0.1, [0.0, 0.0]);
        let mut grid = Grid::filled(g, Cell::Free);
        if let Some(c) = grid.get_mut(5, 5) {
            *c = Cell::Occupied;
        }
        let lone = Blocked::new(&grid);
        assert!(!lone.disc_hits(0.75, 0.75, 0.2));
        assert!(lone.disc_hits(0.73, 0.73, 0.2));
        // Outside the grid blocks.
        assert!(b.disc_hits(-1.0, 0.5, 0.05));
    }

    #[test]
    fn limits_clamp_speed_and_acceleration() {
        let v = VehicleConfig::default();
        let out = v.limit(VelocityCommand::STOP, VelocityCommand::new(5.0, -9.0), 0.1);
        assert!((out.v - 0.2).abs() < 1e-12);
        assert!((out.w + 0.6).abs() < 1e-12);
        let mut cur = VelocityCommand::STOP;
        for _ in 0..100 {
            cur = v.limit(cur, VelocityCommand::new(5.0, -9.0), 0.1);
        }
        assert_eq!(cur, VelocityCommand::new(1.0, -2.0));
        let nan = v.limit(cur, VelocityCommand::new(f64::NAN, 0.0), 1.0);
        assert_eq!(nan.v, 0.0);
    }
}
