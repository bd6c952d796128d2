//! Simulated 2-D laser scanner: exact ray casting on the world grid plus other robots as discs.
//!
//! Ranges are exact before noise: a beam's range is the distance from the sensor to the point
//! where it *enters* the first blocking cell (occupied, unknown or outside the map), found by
//! [`cairn_core::raycast::traverse`] and the slab entry parameter of that cell, or to the first
//! intersection with another robot's disc, whichever is nearer.
//!
//! "No return" is `f32::INFINITY`: a beam that hits nothing within `range_max`, a dropped-out
//! beam, or a noisy reading that would exceed `range_max`. Consumers treat every non-finite range
//! as a max-range reading without a hit.

use std::f64::consts::TAU;

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Deserialize;

use super::vehicle::Blocked;

/// The scanner.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LaserConfig {
    /// Number of beams, at most 10 000 (the wire contract's limit). Default 360.
    pub beams: u32,
    /// Field of view, radians, centred on the sensor's x axis. `2π` (the default) is a full
    /// circle without a duplicated beam at ±π.
    pub fov: f64,
    /// Longest measurable range, metres. Default 10.
    pub range_max: f64,
    /// Standard deviation of the additive Gaussian range noise, metres. Default 0.01.
    pub noise_sigma: f64,
    /// Probability in `[0, 1]` that a beam returns nothing. Default 0.
    pub dropout: f64,
    /// Sensor mounting pose in the robot frame `[x m, y m, yaw rad]`. Default at the centre.
    pub offset: [f64; 3],
}

impl Default for LaserConfig {
    fn default() -> Self {
        Self {
            beams: 360,
            fov: TAU,
            range_max: 10.0,
            noise_sigma: 0.01,
            dropout: 0.0,
            offset: [0.0; 3],
        }
    }
}

impl LaserConfig {
    /// Angle of beam 0 in the sensor frame, radians.
    pub fn angle_min(&self) -> f64 {
        -0.5 * self.fov
    }

    /// Angle between neighbouring beams, radians.
    pub fn angle_increment(&self) -> f64 {
        let full_circle = self.fov >= TAU - 1e-9;
        if full_circle {
            self.fov / f64::from(self.beams.max(1))
        } else if self.beams > 1 {
            self.fov / f64::from(self.beams - 1)
        } else {
            0.0
        }
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        let most = cairn_proto::limits::MAX_BEAMS;
        if self.beams == 0 || self.beams as usize > most {
            // The wire contract's limit: a live world could not send a longer scan.
            return Err(format!(
                "laser.beams must be in 1..={most} (got {})",
                self.beams
            ));
        }
        if !(self.fov.is_finite() && self.fov > 0.0 && self.fov <= TAU + 1e-9) {
            return Err(format!(
                "laser.fov must be in (0, 2π] radians (got {})",
                self.fov
            ));
        }
        if !(self.range_max.is_finite() && self.range_max > 0.0) {
            return Err(format!(
                "laser.range_max must be finite and > 0 (got {})",
                self.range_max
            ));
        }
        if !(self.noise_sigma.is_finite() && self.noise_sigma >= 0.0) {
            return Err(format!(
                "laser.noise_sigma must be finite and >= 0 (got {})",
                self.noise_sigma
            ));
        }
        if !(0.0..=1.0).contains(&self.dropout) {
            return Err(format!(
                "laser.dropout is a probability in [0, 1] (got {})",
                self.dropout
            ));
        }
        if !self.offset.iter().all(|v| v.is_finite()) {
            return Err("laser.offset must be finite".into());
        }
        Ok(())
    }
}

/// What stopped a beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Hit {
    /// A blocking cell or another robot at this distance, metres.
    At(f64),
    /// Nothing within range.
    Nothing,
}

/// A disc another beam may hit: world centre and radius, metres.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Disc {
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) r: f64,
}

/// Distance along the unit direction `(dx, dy)` from `(sx, sy)` to the first crossing of the
/// disc boundary ahead, if any. A sensor inside a disc sees it at range 0.
fn ray_disc(sx: f64, sy: f64, dx: f64, dy: f64, disc: &Disc) -> Option<f64> {
    let fx = sx - disc.x;
    let fy = sy - disc.y;
    let b = fx * dx + fy * dy;
    let c = fx * fx + fy * fy - disc.r * disc.r;
    if c <= 0.0 {
        return Some(0.0);
    }
    let disc2 = b * b - c;
    if disc2 < 0.0 || b > 0.0 {
        return None;
    }
    Some(-b - disc2.sqrt())
}

/// Casts one beam from world point `(sx, sy)` at world angle `angle`, up to `range_max`.
/// `observe(index)` is called for every in-grid cell the beam passes through, including the
/// blocking cell it stops in.
pub(crate) fn cast(
    blocked: &Blocked,
    sx: f64,
    sy: f64,
    angle: f64,
    range_max: f64,
    discs: &[Disc],
    mut observe: impl FnMut(usize),
) -> Hit {
    let (dy, dx) = angle.sin_cos();
    let mut limit = range_max;
    let mut robot_hit = false;
    for d in discs {
        if let Some(t) = ray_disc(sx, sy, dx, dy, d)
            && t < limit
        {
            limit = t;
            robot_hit = true;
        }
    }
    let geometry = blocked.geometry();
    let res = geometry.resolution;
    let start = geometry.world_to_grid(sx, sy);
    let end = geometry.world_to_grid(sx + dx * limit, sy + dy * limit);
    // The visit only notes the stopping cell: kept this small, it is inlined into the
    // traversal's loop. With the wall's distance computed inside it, it was a call per cell
    // (with its register saves), half of the laser's time.
    let mut stop: Option<(i64, i64)> = None;
    traverse_cells(start, end, |x, y| {
        let stops = match geometry.index(x, y) {
            Some(i) => {
                observe(i);
                blocked.cell(i)
            }
            None => true,
        };
        if stops {
            stop = Some((x, y));
        }
        !stops
    });
    // Slab entry: the later of the parameters at which the beam enters the stopping cell's x
    // and y bands (grid units, scaled to metres by the resolution).
    let wall = stop.map(|(x, y)| {
        let tx = slab_entry(x, start[0], dx);
        let ty = slab_entry(y, start[1], dy);
        (tx.max(ty).max(0.0) * res).min(limit)
    });
    match wall {
        Some(t) => Hit::At(t),
        None if robot_hit => Hit::At(limit),
        None => Hit::Nothing,
    }
}

#[inline]
fn traverse_cells(start: [f64; 2], end: [f64; 2], visit: impl FnMut(i64, i64) -> bool) {
    cairn_core::raycast::traverse(start, end, visit);
}

/// Turns an exact hit into a measured range: dropout, then additive Gaussian noise. Always
/// draws one uniform and one normal sample, so the stream stays aligned beam by beam.
pub(crate) fn measure<R: Rng + ?Sized>(
    config: &LaserConfig,
    hit: Hit,
    dropped: bool,
    rng: &mut R,
) -> f32 {
    let n: f64 = StandardNormal.sample(rng);
    if dropped {
        return f32::INFINITY;
    }
    match hit {
        Hit::Nothing => f32::INFINITY,
        Hit::At(t) => {
            let r = (t + config.noise_sigma * n).max(0.0);
            if r > config.range_max {
                f32::INFINITY
            } else {
                r as f32
            }
        }
    }
}

/// The beam parameter at which a beam from `start` going `d` per unit (one axis, grid units)
/// enters the band of cell `cell` on that axis; −∞ for a beam parallel to the band.
#[inline]
fn slab_entry(cell: i64, start: f64, d: f64) -> f64 {
    if d > 0.0 {
        (cell as f64 - start) / d
    } else if d < 0.0 {
        ((cell + 1) as f64 - start) / d
    } else {
        f64::NEG_INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_disc_geometry() {
        let d = Disc {
            x: 3.0,
            y: 0.0,
            r: 1.0,
        };
        assert_eq!(ray_disc(0.0, 0.0, 1.0, 0.0, &d), Some(2.0));
        assert_eq!(ray_disc(0.0, 0.0, -1.0, 0.0, &d), None);
        assert_eq!(ray_disc(0.0, 2.0, 1.0, 0.0, &d), None);
        assert_eq!(ray_disc(3.0, 0.5, 1.0, 0.0, &d), Some(0.0));
    }

    #[test]
    fn increments() {
        let full = LaserConfig::default();
        assert!((full.angle_increment() - TAU / 360.0).abs() < 1e-15);
        let half = LaserConfig {
            beams: 181,
            fov: std::f64::consts::PI,
            ..LaserConfig::default()
        };
        assert!((half.angle_increment() - std::f64::consts::PI / 180.0).abs() < 1e-15);
    }
}
