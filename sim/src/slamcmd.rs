//! `cairn-sim slam`: the agent's SLAM on a recorded CARMEN laser log, offline.
//!
//! Writes `DIR/trajectory.tum` (one pose per scan, the log's times), `DIR/map.png`,
//! `DIR/map.yaml` + `DIR/map.pgm`, `DIR/slam.json` (what the mapper did and how fast), and with
//! a reference trajectory `DIR/ate.json` (`ate_rmse`, `rpe_rmse`, `matched`). Every file is
//! written beside its final name and renamed into place, so a failed run leaves no torn file.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use cairn_slam::{SlamConfig, carmen, eval, mapper, offline};
use serde::Serialize;

/// Timestamps of estimate and reference pair up within this, seconds (the TUM tools' default).
pub const MATCH_TOLERANCE: f64 = 0.02;
/// Log-odds beyond which a rendered cell is occupied (or, negated, free): 0.2 nats, p ≈ 0.55.
const CELL_THRESHOLD: f32 = 0.2;

/// What `slam` is asked.
#[derive(Debug, Clone)]
pub struct SlamRun {
    /// The CARMEN log.
    pub log: PathBuf,
    /// A reference trajectory (TUM) to score against.
    pub reference: Option<PathBuf>,
    /// Output folder.
    pub out: PathBuf,
    /// Readings at or beyond this are "no return", metres.
    pub range_max: f64,
    /// The mapper's settings.
    pub config: SlamConfig,
}

/// `DIR/ate.json`.
#[derive(Debug, Serialize)]
pub struct Ate {
    /// Root mean square position error after the best rigid alignment, metres.
    pub ate_rmse: f64,
    /// Root mean square of consecutive relative motions' translational error, metres.
    pub rpe_rmse: f64,
    /// The same for rotation, radians.
    pub rpe_rot_rmse: f64,
    /// Poses matched by time.
    pub matched: usize,
    /// The raw odometry's ATE against the same reference, metres.
    pub odometry_ate_rmse: f64,
}

/// `DIR/slam.json`.
#[derive(Debug, Serialize)]
pub struct Summary {
    /// Scans in the log.
    pub scans: usize,
    /// Scans the log's parser skipped (lines other than FLASER).
    pub skipped_lines: usize,
    /// Nodes of the pose graph.
    pub nodes: u64,
    /// Scans matched against the map.
    pub matched: usize,
    /// Scans inserted at the odometry's pose (too little map under them).
    pub unmatched: usize,
    /// Scans whose match failed (not inserted).
    pub match_failures: u64,
    /// Loop closures tried and accepted.
    pub loops_tried: u64,
    /// Loop closures accepted.
    pub loops_accepted: u64,
    /// Times the mapper was lost (several failed matches in a row) and found itself again.
    pub relocalisations: u64,
    /// Wall time of the mapping alone (no I/O), seconds.
    pub seconds: f64,
    /// Mean per scan, milliseconds.
    pub ms_per_scan: f64,
    /// The log's duration over the mapping's wall time.
    pub real_time_factor: f64,
    /// Bytes the mapper held at the end.
    pub memory_bytes: usize,
    /// The scores against the reference, if one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ate: Option<Ate>,
}

fn write(path: &Path, text: &str) -> anyhow::Result<()> {
    cairn_core::fsio::write_atomic(path, text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))
}

/// Runs the mapper over the log and writes the outputs; returns the summary.
pub fn run(args: &SlamRun) -> anyhow::Result<Summary> {
    if !(args.range_max.is_finite() && args.range_max > 0.0) {
        bail!(
            "--range-max must be finite and > 0 (got {})",
            args.range_max
        );
    }
    let text = std::fs::read_to_string(&args.log)
        .with_context(|| format!("reading {}", args.log.display()))?;
    let log = carmen::parse(&text, args.range_max)
        .with_context(|| format!("{}: not a CARMEN log", args.log.display()))?;
    if log.scans.is_empty() {
        bail!("{}: no FLASER lines", args.log.display());
    }
    let reference = args
        .reference
        .as_ref()
        .map(|p| -> anyhow::Result<Vec<eval::Stamped>> {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            eval::parse_tum(&text).with_context(|| format!("{}: not a TUM trajectory", p.display()))
        })
        .transpose()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;

    let started = Instant::now();
    let result = offline::run(&log, &args.config)?;
    let seconds = started.elapsed().as_secs_f64();
    let grid = mapper::render(&result.slam).to_cells(CELL_THRESHOLD);

    write(
        &args.out.join("trajectory.tum"),
        &eval::format_tum(&result.trajectory),
    )?;
    cairn_core::mapio::save_png(&grid, &args.out.join("map.png"))?;
    cairn_core::mapio::save_ros(&grid, &args.out.join("map.yaml"))?;

    let ate = match &reference {
        Some(reference) => {
            let e = eval::errors(&result.trajectory, reference, MATCH_TOLERANCE).context(
                "fewer than two poses of the log match the reference's timestamps within 0.02 s",
            )?;
            let o = eval::errors(&log.odometry(), reference, MATCH_TOLERANCE);
            let ate = Ate {
                ate_rmse: e.ate_rmse,
                rpe_rmse: e.rpe_rmse,
                rpe_rot_rmse: e.rpe_rot_rmse,
                matched: e.matched,
                odometry_ate_rmse: o.map_or(f64::NAN, |o| o.ate_rmse),
            };
            write(
                &args.out.join("ate.json"),
                &serde_json::to_string_pretty(&ate)?,
            )?;
            Some(ate)
        }
        None => None,
    };
    let span = log.scans.last().map_or(0.0, |l| l.t) - log.scans[0].t;
    let c = result.slam.counters();
    let summary = Summary {
        scans: log.scans.len(),
        skipped_lines: log.skipped,
        nodes: c.nodes,
        matched: result.sources[2],
        unmatched: result.sources[3],
        match_failures: c.match_failures,
        loops_tried: c.loops_tried,
        loops_accepted: c.loops_accepted,
        relocalisations: c.relocalisations,
        seconds,
        ms_per_scan: seconds * 1e3 / log.scans.len() as f64,
        real_time_factor: span / seconds.max(1e-9),
        memory_bytes: result.slam.memory(),
        ate,
    };
    write(
        &args.out.join("slam.json"),
        &serde_json::to_string_pretty(&summary)?,
    )?;
    Ok(summary)
}
