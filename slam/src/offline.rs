//! A whole log through the mapper, as `cairn-sim slam` runs it: one pose per scan, expressed
//! against the node current at the scan so that later graph corrections move it too.

use cairn_core::Pose2;

use crate::carmen::Log;
use crate::config::{ConfigError, SlamConfig};
use crate::eval::Stamped;
use crate::mapper::{Slam, Source};
use crate::se2::{between, compose};

/// What a run produced.
#[derive(Debug, Clone)]
pub struct Run {
    /// The mapper at the end, graph optimised.
    pub slam: Slam,
    /// One pose per accepted scan, the log's times.
    pub trajectory: Vec<Stamped>,
    /// Scans per how their pose was found: first, odometry, matched, unmatched, failed,
    /// relocalised.
    pub sources: [usize; 6],
    /// Scans the mapper refused.
    pub refused: usize,
}

fn slot(s: Source) -> usize {
    match s {
        Source::First => 0,
        Source::Odometry => 1,
        Source::Matched => 2,
        Source::Unmatched => 3,
        Source::MatchFailed => 4,
        Source::Relocalised => 5,
    }
}

/// Runs `log` through a mapper whose map frame starts at the first scan's odometry pose; an
/// invalid `cfg` is refused.
pub fn run(log: &Log, cfg: &SlamConfig) -> Result<Run, ConfigError> {
    let start = log.scans.first().map_or(Pose2::default(), |s| s.odom);
    let mut slam = Slam::new(cfg.clone(), start)?;
    let mut anchors: Vec<(f64, Option<usize>, Pose2)> = Vec::with_capacity(log.scans.len());
    let mut sources = [0usize; 6];
    let mut refused = 0;
    for s in &log.scans {
        match slam.add_scan(s.t, s.odom, &s.scan) {
            Ok(outcome) => {
                sources[slot(outcome.source)] += 1;
                let node = slam.node_count().checked_sub(1);
                let rel = node
                    .and_then(|i| slam.node_pose(i))
                    .map_or(outcome.pose, |p| between(p, outcome.pose));
                anchors.push((s.t, node, rel));
            }
            Err(_) => refused += 1,
        }
    }
    slam.optimise();
    let trajectory = anchors
        .iter()
        .map(|&(t, node, rel)| Stamped {
            t,
            pose: node
                .and_then(|i| slam.node_pose(i))
                .map_or(rel, |p| compose(p, rel)),
        })
        .collect();
    Ok(Run {
        slam,
        trajectory,
        sources,
        refused,
    })
}
