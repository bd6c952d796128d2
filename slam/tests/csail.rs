//! The mapper on a real laser log: MIT CSAIL's third floor (datasets/README.md), 406 scans at
//! about 1 Hz, raw odometry 8.7 m RMS off the GMapping reference after alignment.

use std::path::PathBuf;

use cairn_slam::{SlamConfig, carmen, eval, offline};

fn data(name: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../datasets/csail")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_csail_log_maps_close_to_the_gmapping_reference() {
    let log = carmen::parse(&data("csail.clf"), 81.9).expect("the log parses");
    let reference = eval::parse_tum(&data("csail.reference.tum")).expect("the reference parses");
    assert_eq!(log.scans.len(), 406);
    let run = offline::run(&log, &SlamConfig::default()).expect("valid");
    assert_eq!(run.trajectory.len(), 406, "one pose per scan");
    let e = eval::errors(&run.trajectory, &reference, 0.02).expect("poses match by time");
    assert_eq!(e.matched, 406);
    let o = eval::errors(&log.odometry(), &reference, 0.02).expect("odometry matches");
    assert!(o.ate_rmse > 8.0, "the raw odometry is far off: {o:?}");
    // Measured 0.117 m (docs/tuning.md#slam); the goal is 0.10 m. The bound catches a
    // regression of a quarter.
    assert!(e.ate_rmse < 0.15, "ATE {:.3} m", e.ate_rmse);
    assert!(e.rpe_rmse < 0.08, "RPE {:.3} m", e.rpe_rmse);
    let c = run.slam.counters();
    assert!(c.loops_accepted > 0, "loops were closed: {c:?}");
    assert!(c.match_failures <= 5, "{c:?}");
}

#[test]
fn the_same_log_gives_the_same_trajectory() {
    let mut log = carmen::parse(&data("csail.clf"), 81.9).expect("the log parses");
    log.scans.truncate(80);
    let a = offline::run(&log, &SlamConfig::default()).expect("valid");
    let b = offline::run(&log, &SlamConfig::default()).expect("valid");
    assert_eq!(a.trajectory, b.trajectory);
}
