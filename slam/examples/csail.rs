//! Tuning harness: the shipped CSAIL log through the mapper with settings overridden from the
//! environment, one line of ATE, RPE, time and counters (docs/tuning.md#slam). Run from the
//! repository root:
//!
//! ```sh
//! TW=100 LOOP_EVERY=3 cargo run --release -p cairn-slam --example csail
//! BLOCKS=20 cargo run --release -p cairn-slam --example csail   # + max error per 20 scans
//! ```
//!
//! Another log: `LOG=x.clf REF=x.tum RANGE_MAX=10` (`LIMIT=n`: its first n scans only).
//!
//! Overrides: MIN_SCORE, MIN_OVERLAP, LIN_FLOOR, ANG_FLOOR, K (motion k_r = k_l), LOOP_EVERY,
//! LOOP_SCORE, LOOP_WIN, LOOP_TRAVEL, SPS (scans per submap), SIGMA (field), RSIG (refinement field), RES (cell size), OPT_EVERY, ODO_SIG, LOC_SIG,
//! CL_SIG, TW / RW (Gauss-Newton pulls), HUBER, HIT (p_hit).
use cairn_slam::{SlamConfig, carmen, eval, offline};

fn main() {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    let path = |k: &str, default: &str| std::env::var(k).unwrap_or_else(|_| default.to_owned());
    let text = std::fs::read_to_string(path("LOG", "datasets/csail/csail.clf")).expect("log");
    let reference = eval::parse_tum(
        &std::fs::read_to_string(path("REF", "datasets/csail/csail.reference.tum")).expect("ref"),
    )
    .expect("tum");
    let mut log = carmen::parse(&text, env("RANGE_MAX").unwrap_or(81.9)).expect("parse");
    if let Some(n) = env("LIMIT") {
        log.scans.truncate(n as usize);
    }
    let mut cfg = SlamConfig::default();
    if let Some(v) = env("MIN_SCORE") {
        cfg.accept.min_score = v as f32;
    }
    if let Some(v) = env("MIN_OVERLAP") {
        cfg.accept.min_overlap = v as f32;
    }
    if let Some(v) = env("LIN_FLOOR") {
        cfg.search.linear_floor = v;
    }
    if let Some(v) = env("ANG_FLOOR") {
        cfg.search.angular_floor = v;
    }
    if let Some(v) = env("K") {
        cfg.motion.k_r = v;
        cfg.motion.k_l = v;
    }
    if let Some(v) = env("LOOP_EVERY") {
        cfg.loops.every = v as usize;
    }
    if let Some(v) = env("LOOP_SCORE") {
        cfg.loops.min_score = v as f32;
    }
    if let Some(v) = env("SPS") {
        cfg.scans_per_submap = v as usize;
    }
    if let Some(v) = env("SIGMA") {
        cfg.field_sigma = v;
    }
    if let Some(v) = env("RES") {
        cfg.resolution = v;
    }
    if let Some(v) = env("RSIG") {
        cfg.refine_sigma = v;
    }
    if let Some(v) = env("OPT_EVERY") {
        cfg.optimise_every = v as usize;
    }
    if let Some(v) = env("LOOP_TRAVEL") {
        cfg.loops.travel = v;
    }
    if let Some(v) = env("LOOP_WIN") {
        cfg.loops.linear_window = v;
    }
    if let Some(v) = env("ODO_SIG") {
        cfg.constraints.odometry_sigma_xy = v;
        cfg.constraints.odometry_sigma_yaw = v;
    }
    if let Some(v) = env("LOC_SIG") {
        cfg.constraints.local_sigma_xy = v;
        cfg.constraints.local_sigma_yaw = v / 2.0;
    }
    if let Some(v) = env("CL_SIG") {
        cfg.constraints.closure_sigma_xy = v;
        cfg.constraints.closure_sigma_yaw = v / 2.0;
    }
    if let Some(v) = env("TW") {
        cfg.refine.translation_weight = v;
    }
    if let Some(v) = env("RW") {
        cfg.refine.rotation_weight = v;
    }
    if let Some(v) = env("HUBER") {
        cfg.constraints.huber = v;
    }
    if let Some(v) = env("HIT") {
        cfg.sensor = cairn_core::occupancy::SensorModel {
            max_range: cfg.sensor.max_range,
            ..cairn_core::occupancy::SensorModel::from_probabilities(v, 0.45, 0.12, 0.97)
        };
    }
    let t0 = std::time::Instant::now();
    let run = offline::run(&log, &cfg).expect("valid settings");
    let dt = t0.elapsed().as_secs_f64();
    let e = eval::errors(&run.trajectory, &reference, 0.02).expect("errors");
    let eo = eval::errors(&log.odometry(), &reference, 0.02).expect("errors");
    if std::env::var_os("BLOCKS").is_some() {
        let pairs = eval::associate(&run.trajectory, &reference, 0.02);
        let mut line = String::new();
        for (k, chunk) in pairs
            .chunks(
                std::env::var("BLOCKS")
                    .ok()
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(20),
            )
            .enumerate()
        {
            let m: f64 = chunk
                .iter()
                .map(|(a, b)| {
                    let a = cairn_slam::se2::compose(e.alignment, *a);
                    a.distance(b)
                })
                .fold(0.0, f64::max);
            line += &format!("{}:{:.2} ", k, m);
        }
        println!("{line}");
    }
    println!(
        "ate {:.3} rpe {:.3} rot {:.4} matched {} | odom ate {:.3} | {:.2} s, {:.2} ms/scan | sources {:?} {:?}",
        e.ate_rmse,
        e.rpe_rmse,
        e.rpe_rot_rmse,
        e.matched,
        eo.ate_rmse,
        dt,
        dt * 1e3 / log.scans.len() as f64,
        run.sources,
        run.slam.counters()
    );
}
