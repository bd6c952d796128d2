//! The mapper's settings, with the reasons for their defaults.

use cairn_core::occupancy::SensorModel;
use nalgebra::{Matrix3, Vector3};
use thiserror::Error;

use crate::matcher::Refine;
use crate::se2::MotionModel;

/// A setting out of its range.
#[derive(Debug, Error, PartialEq)]
#[error("slam.{name}: {reason}")]
pub struct ConfigError {
    /// The setting.
    pub name: &'static str,
    /// Its range.
    pub reason: String,
}

/// Where the scan matcher looks around the odometry's prediction: `floor + sigmas·σ`, capped,
/// with σ the motion model's standard deviation of the motion since the last node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    /// Standard deviations of the odometry's prediction covered.
    pub sigmas: f64,
    /// Least half-width of the positions searched, metres.
    pub linear_floor: f64,
    /// Largest half-width, metres.
    pub linear_max: f64,
    /// Least half-width of the headings searched, radians.
    pub angular_floor: f64,
    /// Largest half-width, radians.
    pub angular_max: f64,
    /// Score below which branch and bound prunes (all points, unknown cells at 0.1).
    pub prune_score: f32,
}

/// When a match is taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Accept {
    /// Least fraction of the scan's points on observed cells of the submap for the match to be
    /// judged; below it the scan is inserted at the odometry's prediction (there is too little
    /// map to match against: the robot looks into new space).
    pub min_overlap: f32,
    /// Least mean occupancy probability at the points on observed cells. A match below it
    /// failed: the scan is not inserted and the pose stays the odometry's.
    pub min_score: f32,
}

/// The loop-closure search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loops {
    /// Every how many nodes one is matched against finished submaps (0: never).
    pub every: usize,
    /// Finished submaps whose origin is within this of the node are candidates, metres.
    pub search_distance: f64,
    /// Candidates tried per node, nearest first.
    pub per_node: usize,
    /// Half-width of the positions searched around the graph's estimate, metres.
    pub linear_window: f64,
    /// Half-width of the headings searched, radians.
    pub angular_window: f64,
    /// Least score for a closure (all points, unknown cells at 0.1).
    pub min_score: f32,
    /// Least fraction of points on observed cells.
    pub min_overlap: f32,
    /// After a closure to a submap, the next this many nodes are not matched against it.
    pub spacing: usize,
    /// After any closure, no node is matched until the robot has driven this far, metres (0:
    /// no such wait). A robot that keeps to a few rooms is next to finished submaps all the
    /// time; without it every other node was searched, which cost most of the mapper's time.
    pub travel: f64,
}

/// Finding the robot again after failed matches (a wheel slip, a robot carried elsewhere).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relocalise {
    /// Failed matches in a row after which the mapper is lost (0: never).
    pub after: usize,
    /// While lost, every how many scans a search is made.
    pub every: usize,
    /// Submaps whose origin is within this of the dead-reckoned pose are searched, metres.
    pub search_distance: f64,
    /// Submaps searched per attempt, nearest first.
    pub submaps: usize,
    /// Half-width of the positions searched, metres (all headings are).
    pub linear_window: f64,
    /// Searches in a row that must agree on a pose (carried along by the odometry) before it
    /// is taken.
    pub confirm: usize,
    /// How far two searches may disagree and still agree, metres ...
    pub agree_distance: f64,
    /// ... and radians.
    pub agree_angle: f64,
}

/// Standard deviations of the graph's edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Constraints {
    /// A scan matched into a submap: position, metres.
    pub local_sigma_xy: f64,
    /// A scan matched into a submap: heading, radians.
    pub local_sigma_yaw: f64,
    /// A loop closure: position, metres.
    pub closure_sigma_xy: f64,
    /// A loop closure: heading, radians.
    pub closure_sigma_yaw: f64,
    /// Added to every odometry edge's covariance (the motion model's covers only the wheels):
    /// position, metres.
    pub odometry_sigma_xy: f64,
    /// The same for the heading, radians.
    pub odometry_sigma_yaw: f64,
    /// Huber threshold of loop closures, in standard deviations.
    pub huber: f64,
}

impl Constraints {
    fn information(sxy: f64, syaw: f64) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(
            1.0 / (sxy * sxy),
            1.0 / (sxy * sxy),
            1.0 / (syaw * syaw),
        ))
    }
    /// Information of a scan-to-submap edge.
    pub fn local(&self) -> Matrix3<f64> {
        Self::information(self.local_sigma_xy, self.local_sigma_yaw)
    }
    /// Information of a loop closure.
    pub fn closure(&self) -> Matrix3<f64> {
        Self::information(self.closure_sigma_xy, self.closure_sigma_yaw)
    }
    /// Covariance added to each odometry edge's.
    pub fn odometry_floor(&self) -> Matrix3<f64> {
        let (a, b) = (
            self.odometry_sigma_xy.powi(2),
            self.odometry_sigma_yaw.powi(2),
        );
        Matrix3::from_diagonal(&Vector3::new(a, a, b))
    }
}

/// Everything the mapper is told.
#[derive(Debug, Clone, PartialEq)]
pub struct SlamConfig {
    /// Submap cell size, metres.
    pub resolution: f64,
    /// Readings below this are dropped (the robot's own body), metres.
    pub min_range: f64,
    /// Points used for matching are thinned to one per square of this side, metres.
    pub voxel: f64,
    /// Range the heading step of the search is set for: the farthest point it keeps within a
    /// cell per step, metres.
    pub match_range: f64,
    /// Beams without a return clear free space up to this range, metres (or `sensor.max_range`
    /// if shorter): a missing return says little about what is far away (glass, open doors).
    pub no_return_range: f64,
    /// Standard deviation of the Gaussian the matching field blurs occupied cells by, metres
    /// (two cells: the Gauss-Newton basin is then about six cells wide).
    pub field_sigma: f64,
    /// The same for the field Gauss-Newton refines a local match on, metres (one cell). See
    /// docs/tuning.md#slam: 0.1 (the search's) drifted on simulated logs (office 300 s: ATE
    /// 0.78 m against 0.10 m for odometry alone).
    pub refine_sigma: f64,
    /// The inverse sensor model (hit, miss, clamps, `max_range`, `sensor_offset`).
    pub sensor: SensorModel,
    /// The odometry's error model.
    pub motion: MotionModel,
    /// The local search window.
    pub search: Search,
    /// When a local match is taken.
    pub accept: Accept,
    /// Gauss-Newton refinement.
    pub refine: Refine,
    /// A node is made once the robot moved this far since the last, metres...
    pub node_min_distance: f64,
    /// ... or turned this far, radians ...
    pub node_min_angle: f64,
    /// ... or this much time passed, seconds.
    pub node_max_interval: f64,
    /// Scans per submap; a new submap starts when the newest has half of them, so each scan is
    /// in two.
    pub scans_per_submap: usize,
    /// Least nodes between optimisations; there is one only after a loop closure.
    pub optimise_every: usize,
    /// Loop closing.
    pub loops: Loops,
    /// Relocalisation when lost.
    pub relocalise: Relocalise,
    /// The graph's edge weights.
    pub constraints: Constraints,
}

impl Default for SlamConfig {
    fn default() -> Self {
        let mut sensor = SensorModel::from_probabilities(0.62, 0.45, 0.12, 0.97);
        sensor.max_range = 20.0;
        SlamConfig {
            resolution: 0.05,
            min_range: 0.1,
            voxel: 0.05,
            match_range: 10.0,
            field_sigma: 0.1,
            refine_sigma: 0.05,
            no_return_range: 5.0,
            sensor,
            motion: MotionModel {
                k_r: 1e-3,
                k_l: 1e-3,
                wheel_base: 0.4,
            },
            search: Search {
                sigmas: 3.0,
                linear_floor: 0.05,
                linear_max: 1.0,
                angular_floor: 0.02,
                angular_max: 0.6,
                prune_score: 0.2,
            },
            accept: Accept {
                min_overlap: 0.3,
                min_score: 0.4,
            },
            refine: Refine {
                iterations: 10,
                translation_weight: 200.0,
                rotation_weight: 0.0,
            },
            node_min_distance: 0.1,
            node_min_angle: 0.05,
            node_max_interval: 5.0,
            scans_per_submap: 40,
            optimise_every: 20,
            loops: Loops {
                every: 2,
                search_distance: 15.0,
                per_node: 2,
                linear_window: 3.0,
                angular_window: 0.35,
                min_score: 0.5,
                min_overlap: 0.5,
                spacing: 10,
                travel: 0.5,
            },
            relocalise: Relocalise {
                after: 3,
                every: 1,
                search_distance: 20.0,
                submaps: 3,
                linear_window: 4.0,
                confirm: 3,
                agree_distance: 0.15,
                agree_angle: 0.1,
            },
            constraints: Constraints {
                local_sigma_xy: 0.02,
                local_sigma_yaw: 0.01,
                closure_sigma_xy: 0.05,
                closure_sigma_yaw: 0.02,
                odometry_sigma_xy: 0.02,
                odometry_sigma_yaw: 0.01,
                huber: 2.0,
            },
        }
    }
}

impl SlamConfig {
    /// Checks every setting's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let positive: [(&'static str, f64); 19] = [
            ("resolution", self.resolution),
            ("voxel", self.voxel),
            ("match_range", self.match_range),
            ("field_sigma", self.field_sigma),
            ("refine_sigma", self.refine_sigma),
            ("no_return_range", self.no_return_range),
            ("sensor.max_range", self.sensor.max_range),
            ("motion.wheel_base", self.motion.wheel_base),
            ("search.sigmas", self.search.sigmas),
            ("search.linear_max", self.search.linear_max),
            ("search.angular_max", self.search.angular_max),
            ("loops.search_distance", self.loops.search_distance),
            (
                "relocalise.search_distance",
                self.relocalise.search_distance,
            ),
            ("relocalise.linear_window", self.relocalise.linear_window),
            (
                "constraints.local_sigma_xy",
                self.constraints.local_sigma_xy,
            ),
            (
                "constraints.local_sigma_yaw",
                self.constraints.local_sigma_yaw,
            ),
            (
                "constraints.closure_sigma_xy",
                self.constraints.closure_sigma_xy,
            ),
            (
                "constraints.closure_sigma_yaw",
                self.constraints.closure_sigma_yaw,
            ),
            ("constraints.huber", self.constraints.huber),
        ];
        check(&positive, |v| v.is_finite() && v > 0.0, "finite and > 0")?;
        let non_negative: [(&'static str, f64); 15] = [
            ("min_range", self.min_range),
            ("motion.k_r", self.motion.k_r),
            ("motion.k_l", self.motion.k_l),
            ("search.linear_floor", self.search.linear_floor),
            ("search.angular_floor", self.search.angular_floor),
            ("loops.linear_window", self.loops.linear_window),
            ("loops.angular_window", self.loops.angular_window),
            ("loops.travel", self.loops.travel),
            ("node_min_distance", self.node_min_distance),
            ("node_min_angle", self.node_min_angle),
            ("node_max_interval", self.node_max_interval),
            (
                "constraints.odometry_sigma_xy",
                self.constraints.odometry_sigma_xy,
            ),
            (
                "constraints.odometry_sigma_yaw",
                self.constraints.odometry_sigma_yaw,
            ),
            ("relocalise.agree_distance", self.relocalise.agree_distance),
            ("relocalise.agree_angle", self.relocalise.agree_angle),
        ];
        check(
            &non_negative,
            |v| v.is_finite() && v >= 0.0,
            "finite and >= 0",
        )?;
        let fractions: [(&'static str, f64); 5] = [
            ("search.prune_score", f64::from(self.search.prune_score)),
            ("accept.min_overlap", f64::from(self.accept.min_overlap)),
            ("accept.min_score", f64::from(self.accept.min_score)),
            ("loops.min_score", f64::from(self.loops.min_score)),
            ("loops.min_overlap", f64::from(self.loops.min_overlap)),
        ];
        check(&fractions, |v| (0.0..=1.0).contains(&v), "within [0, 1]")?;
        if self.relocalise.confirm == 0 {
            return Err(ConfigError {
                name: "relocalise.confirm",
                reason: "must be >= 1".into(),
            });
        }
        if self.scans_per_submap < 2 {
            return Err(ConfigError {
                name: "scans_per_submap",
                reason: "must be >= 2".into(),
            });
        }
        if self.optimise_every == 0 {
            return Err(ConfigError {
                name: "optimise_every",
                reason: "must be >= 1".into(),
            });
        }
        if self.resolution < 0.005 {
            return Err(ConfigError {
                name: "resolution",
                reason: "must be >= 0.005 m".into(),
            });
        }
        Ok(())
    }
}

/// The first of `items` that `ok` refuses, as an error saying it must be `what`.
fn check(
    items: &[(&'static str, f64)],
    ok: impl Fn(f64) -> bool,
    what: &str,
) -> Result<(), ConfigError> {
    match items.iter().find(|(_, v)| !ok(*v)) {
        Some(&(name, v)) => Err(ConfigError {
            name,
            reason: format!("must be {what} (got {v})"),
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_pass_and_mistakes_are_named() {
        assert_eq!(SlamConfig::default().validate(), Ok(()));
        type Spoil = fn(&mut SlamConfig);
        let cases: [(Spoil, &str); 6] = [
            (|c| c.resolution = 0.0, "resolution"),
            (|c| c.field_sigma = f64::NAN, "field_sigma"),
            (|c| c.motion.k_r = -1.0, "motion.k_r"),
            (
                |c| c.constraints.odometry_sigma_yaw = -0.1,
                "constraints.odometry_sigma_yaw",
            ),
            (|c| c.accept.min_score = 1.5, "accept.min_score"),
            (|c| c.relocalise.confirm = 0, "relocalise.confirm"),
        ];
        for (spoil, name) in cases {
            let mut c = SlamConfig::default();
            spoil(&mut c);
            assert_eq!(c.validate().map_err(|e| e.name), Err(name));
        }
    }
}
