//! Benchmark results: the per-run record, `report.json` and `report.md`.
//!
//! `report.json` is an array of [`RunSummary`] objects in the bench's (strategy, seed) order, so
//! two benches of the same inputs give the same bytes apart from `wall_seconds` (the one
//! wall-clock field; [`strip_wall_clock`] removes it for comparisons).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use cairn_coordinator::logic::Strategy;
use serde::{Deserialize, Serialize};

/// Errors writing reports and plots.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Writing a file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Serialising the JSON report failed.
    #[error("cannot serialise the report: {0}")]
    Json(#[from] serde_json::Error),
    /// Drawing a plot failed.
    #[error("cannot draw {path}: {what}")]
    Plot {
        /// The image file.
        path: PathBuf,
        /// The plotting backend's message.
        what: String,
    },
}

/// One run's figures, as written to `report.json`. Times are sim seconds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Strategy name.
    pub strategy: String,
    /// Root seed of the run.
    pub seed: u64,
    /// Number of robots.
    pub robots: usize,
    /// Sim seconds until 50 % of the reachable free cells were observed; `null` if never.
    pub t50: Option<f64>,
    /// Same for 90 %.
    pub t90: Option<f64>,
    /// Same for 99 %.
    pub t99: Option<f64>,
    /// The fastest any fleet leaving from this run's start poses could have observed 50 % of
    /// the reachable free cells, driving at the run's speed limit (`World::coverage_bound`): a
    /// lower bound on `t50` for every strategy, to within the grid's discretisation.
    #[serde(default)]
    pub t50_bound: Option<f64>,
    /// Same for 90 %.
    #[serde(default)]
    pub t90_bound: Option<f64>,
    /// Same for 99 %.
    #[serde(default)]
    pub t99_bound: Option<f64>,
    /// Final fraction of the reachable free cells observed by at least one robot.
    pub coverage: f64,
    /// Metres driven by all robots together.
    pub distance: f64,
    /// Fraction of observed cells observed by more than one robot.
    pub overlap: f64,
    /// Collisions (motions stopped at contact), all robots.
    pub collisions: u64,
    /// Coordinator rounds published (0 for uncoordinated strategies).
    pub rounds: u64,
    /// Sim seconds the run lasted.
    pub sim_seconds: f64,
    /// The longest time any robot tried to reach a goal without getting closer to it or seeing
    /// anything new while reachable unseen cells remained, seconds (`crate::judge::StallMeter`);
    /// `null` where it was not measured (the live world).
    #[serde(default)]
    pub max_stall_s: Option<f64>,
    /// The longest stretch of the coverage curve, before it reached 99 % or the run ended, over
    /// which coverage rose by less than 0.1 % of the reachable cells, seconds.
    #[serde(default)]
    pub max_flat_s: f64,
    /// Why the run ended: `"explored"` or `"max_time"`.
    pub ended: String,
    /// Wall-clock seconds the run took (the only non-deterministic field).
    pub wall_seconds: f64,
    /// Where the agents' poses came from: `"truth"` (the simulator's localisation, truth plus
    /// noise) or `"slam"` (their own SLAM from a known start).
    #[serde(default)]
    pub localization: String,
    /// The agents' pose estimates against the true poses, sampled once a second: the RMS
    /// position error after the best rigid alignment (TUM ATE; Sturm et al., IROS 2012) per
    /// robot, and over all robots' samples, metres.
    #[serde(default)]
    pub ate_rmse_robots: Vec<f64>,
    /// See `ate_rmse_robots`.
    #[serde(default)]
    pub ate_rmse: Option<f64>,
    /// RMS translational error of the one-second relative motions (TUM RPE), all robots, metres.
    #[serde(default)]
    pub rpe_rmse: Option<f64>,
    /// Fraction of the cells robot 0's merged map knows (free or occupied) whose class agrees
    /// with the true map at the cell's centre.
    #[serde(default)]
    pub map_accuracy: Option<f64>,
}

/// Everything one run produced, for reports and plots.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The summary row.
    pub summary: RunSummary,
    /// (sim seconds, coverage fraction) samples, increasing in time.
    pub coverage_curve: Vec<(f64, f64)>,
    /// Each robot's true positions (world metres), sampled at a fixed interval.
    pub trajectories: Vec<Vec<[f64; 2]>>,
}

/// Writes `text` to `path` atomically ([`cairn_core::fsio::write_atomic`]).
pub(crate) fn write_file(path: &Path, text: &str) -> Result<(), ReportError> {
    cairn_core::fsio::write_atomic(path, text.as_bytes()).map_err(|source| ReportError::Io {
        path: path.to_owned(),
        source,
    })
}

/// The JSON report: an array of summaries, pretty-printed, newline-terminated.
pub fn to_json(runs: &[RunSummary]) -> Result<String, ReportError> {
    let mut s = serde_json::to_string_pretty(runs)?;
    s.push('\n');
    Ok(s)
}

/// Removes `wall_seconds` from every object of a `report.json` text, for byte comparisons of
/// runs. Returns the re-serialised text.
pub fn strip_wall_clock(json: &str) -> Result<String, ReportError> {
    let mut value: serde_json::Value = serde_json::from_str(json)?;
    if let Some(runs) = value.as_array_mut() {
        for run in runs {
            if let Some(obj) = run.as_object_mut() {
                obj.remove("wall_seconds");
            }
        }
    }
    Ok(serde_json::to_string_pretty(&value)?)
}

/// Median and spread (min, max) of a sample; `None` for an empty sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Median (mean of the two middle values for even counts).
    pub median: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (NaN-free); `None` if empty.
    pub fn of(values: &[f64]) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            (v[n / 2 - 1] + v[n / 2]) / 2.0
        };
        Some(Spread {
            median,
            min: v[0],
            max: v[n - 1],
        })
    }
}

fn cell(s: Option<Spread>, digits: usize) -> String {
    match s {
        Some(s) => format!("{:.d$} ({:.d$}–{:.d$})", s.median, s.min, s.max, d = digits),
        None => "–".to_owned(),
    }
}

/// A time statistic over seeds where some runs never reached the level: the median counts a
/// missing time as +∞ (it is later than any reached one), so the median is reported only when
/// more than half the runs reached it.
fn time_cell(values: &[Option<f64>]) -> String {
    let reached: Vec<f64> = values.iter().flatten().copied().collect();
    let missing = values.len() - reached.len();
    let mut all: Vec<f64> = reached.clone();
    all.extend(std::iter::repeat_n(f64::INFINITY, missing));
    let Some(s) = Spread::of(&all) else {
        return "–".to_owned();
    };
    let med = if s.median.is_finite() {
        format!("{:.1}", s.median)
    } else {
        "never".to_owned()
    };
    let max = if s.max.is_finite() {
        format!("{:.1}", s.max)
    } else {
        "never".to_owned()
    };
    let lo = if s.min.is_finite() {
        format!("{:.1}", s.min)
    } else {
        "never".to_owned()
    };
    format!("{med} ({lo}–{max})")
}

/// Inputs of the bench that the Markdown report restates.
#[derive(Debug, Clone)]
pub struct ReportContext {
    /// Map file.
    pub map: String,
    /// Map size, cells.
    pub size: (u32, u32),
    /// Cell size, metres.
    pub resolution: f64,
    /// Free cells reachable from the start.
    pub reachable_cells: usize,
    /// What the robots' footprint can reach of the map (`None`: not computed).
    pub passability: Option<crate::world::Passability>,
    /// Robots per run.
    pub robots: usize,
    /// Time limit, sim seconds.
    pub max_time: f64,
    /// The command line that produced the report.
    pub command: String,
    /// Image files (relative to the report) to embed, with a caption each.
    pub images: Vec<(String, String)>,
}

/// The Markdown report: the setup, one table row per strategy (median and min–max over seeds),
/// the head-to-head t99 ratios, and the plots.
pub fn to_markdown(runs: &[RunSummary], ctx: &ReportContext) -> String {
    let mut by: BTreeMap<(usize, String), Vec<&RunSummary>> = BTreeMap::new();
    for r in runs {
        // Keep the strategies in their canonical order, unknown names last.
        let rank = r.strategy.parse::<Strategy>().map_or(usize::MAX, |s| {
            Strategy::ALL.iter().position(|&k| k == s).unwrap_or(0)
        });
        by.entry((rank, r.strategy.clone())).or_default().push(r);
    }
    let mut md = String::new();
    let _ = writeln!(md, "# Exploration benchmark\n");
    let _ = writeln!(
        md,
        "- map: `{}` ({}×{} cells at {} m; {} free cells reachable from the start)",
        ctx.map, ctx.size.0, ctx.size.1, ctx.resolution, ctx.reachable_cells
    );
    if let Some(p) = &ctx.passability {
        let m = |v: Option<f64>| v.map_or("none".to_owned(), |v| format!("{v:.2} m"));
        let _ = writeln!(
            md,
            "- a robot of radius {} m keeping {} m from walls covers {:.1} % of the map's free \
             cells from the largest region it can drive in; narrowest passage on the way: {}; \
             widest passage into free space it cannot reach: {}",
            p.robot_radius,
            p.clearance,
            100.0 * p.reachable_fraction,
            m(p.narrowest_passage_m),
            m(p.widest_closed_passage_m)
        );
    }
    let _ = writeln!(
        md,
        "- robots: {}; time limit: {} s (sim)",
        ctx.robots, ctx.max_time
    );
    let _ = writeln!(md, "- command: `{}`", ctx.command);
    let _ = writeln!(
        md,
        "\nEach cell: median (min–max) over seeds. tXX = sim seconds until XX % of the reachable \
         free cells were observed (\"never\" when the run ended first; a median is \"never\" when \
         half the runs or more did not get there). max stall = the longest a robot tried to reach \
         its goal without getting 1 m closer than it had been to that place, or seeing anything \
         new, while unseen reachable cells remained; max flat = the longest stretch before 99 % over which coverage rose by less \
         than 0.1 %. speed = sim seconds per wall second.\n"
    );
    let _ = writeln!(
        md,
        "| strategy | runs | t50 s | t90 s | t99 s | coverage % | max stall s | max flat s | distance m | overlap % | collisions | rounds | speed × |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for ((_, name), rs) in &by {
        let f = |g: &dyn Fn(&RunSummary) -> f64| {
            Spread::of(&rs.iter().map(|r| g(r)).collect::<Vec<_>>())
        };
        let t = |g: &dyn Fn(&RunSummary) -> Option<f64>| {
            time_cell(&rs.iter().map(|r| g(r)).collect::<Vec<_>>())
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            name,
            rs.len(),
            t(&|r| r.t50),
            t(&|r| r.t90),
            t(&|r| r.t99),
            cell(f(&|r| 100.0 * r.coverage), 2),
            cell(
                Spread::of(&rs.iter().filter_map(|r| r.max_stall_s).collect::<Vec<_>>()),
                0
            ),
            cell(f(&|r| r.max_flat_s), 0),
            cell(f(&|r| r.distance), 0),
            cell(f(&|r| 100.0 * r.overlap), 1),
            cell(f(&|r| r.collisions as f64), 0),
            cell(f(&|r| r.rounds as f64), 0),
            cell(
                f(&|r| if r.wall_seconds > 0.0 {
                    r.sim_seconds / r.wall_seconds
                } else {
                    f64::INFINITY
                }),
                0
            ),
        );
    }
    let median_t99 = |name: &str| -> Option<f64> {
        let v: Vec<Option<f64>> = runs
            .iter()
            .filter(|r| r.strategy == name)
            .map(|r| r.t99)
            .collect();
        if v.is_empty() {
            return None;
        }
        let mut all: Vec<f64> = v.iter().map(|t| t.unwrap_or(f64::INFINITY)).collect();
        all.sort_by(f64::total_cmp);
        Spread::of(&all).map(|s| s.median).filter(|m| m.is_finite())
    };
    let names: Vec<&String> = by.keys().map(|(_, n)| n).collect();
    if names.len() > 1 {
        let _ = writeln!(md, "\n## Median t99 ratios (row / column)\n");
        let mut header = String::from("| |");
        let mut rule = String::from("|---|");
        for n in &names {
            let _ = write!(header, " {n} |");
            rule.push_str("---|");
        }
        let _ = writeln!(md, "{header}\n{rule}");
        for a in &names {
            let mut row = format!("| {a} |");
            for b in &names {
                match (median_t99(a), median_t99(b)) {
                    (Some(x), Some(y)) if y > 0.0 => {
                        let _ = write!(row, " {:.2} |", x / y);
                    }
                    _ => row.push_str(" – |"),
                }
            }
            let _ = writeln!(md, "{row}");
        }
    }
    bound_section(&mut md, &by);
    if !ctx.images.is_empty() {
        let _ = writeln!(md, "\n## Plots\n");
        for (file, caption) in &ctx.images {
            let _ = writeln!(md, "![{caption}]({file})\n\n{caption}\n");
        }
    }
    md
}

/// The "lower bound" section: per strategy, the median over its runs of t99 / t99_bound (each run
/// against the bound of its own start), and the bounds themselves (one per seed).
fn bound_section(md: &mut String, by: &BTreeMap<(usize, String), Vec<&RunSummary>>) {
    let mut seeds: BTreeMap<u64, Option<f64>> = BTreeMap::new();
    for r in by.values().flatten() {
        seeds.entry(r.seed).or_insert(r.t99_bound);
    }
    let bounds: Vec<Option<f64>> = seeds.values().copied().collect();
    if bounds.iter().all(Option::is_none) {
        return;
    }
    let _ = writeln!(
        md,
        "\n## Against the lower bound\n\nThe bound is the fastest any fleet leaving from a run's \
         start poses could observe the cells, driving straight at the speed limit with no turning \
         and no knowledge to gather (`t99_bound` in report.json). Median t99 bound over seeds: {} s.\n",
        time_cell(&bounds)
    );
    let _ = writeln!(
        md,
        "| strategy | t99 / t99 bound (runs that reached 99 %) |\n|---|---|"
    );
    for ((_, name), rs) in by {
        let ratios: Vec<f64> = rs
            .iter()
            .filter_map(|r| Some(r.t99? / r.t99_bound.filter(|b| *b > 0.0)?))
            .collect();
        let _ = writeln!(md, "| {name} | {} |", cell(Spread::of(&ratios), 2));
    }
    let trivial: Vec<String> = seeds
        .iter()
        .filter(|(_, b)| b.is_some_and(|b| b <= 0.0))
        .map(|(s, _)| s.to_string())
        .collect();
    if !trivial.is_empty() {
        let _ = writeln!(
            md,
            "\n**Runs that measure nothing:** with seed(s) {} the fleet had 99 % of its reachable \
             cells in sight at the start (t99 bound 0 s); read their times as no evidence.",
            trivial.join(", ")
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(strategy: &str, seed: u64, t99: Option<f64>) -> RunSummary {
        RunSummary {
            strategy: strategy.to_owned(),
            seed,
            robots: 2,
            t50: Some(1.0),
            t90: Some(2.0),
            t99,
            t50_bound: Some(0.5),
            t90_bound: Some(1.0),
            t99_bound: Some(1.5),
            coverage: 0.995,
            distance: 10.0,
            overlap: 0.25,
            collisions: 0,
            rounds: 3,
            sim_seconds: 100.0,
            max_stall_s: Some(4.0),
            max_flat_s: 12.0,
            ended: "explored".to_owned(),
            wall_seconds: 0.5,
            localization: "truth".to_owned(),
            ate_rmse_robots: vec![0.01, 0.02],
            ate_rmse: Some(0.015),
            rpe_rmse: Some(0.005),
            map_accuracy: Some(0.99),
        }
    }

    #[test]
    fn spread_is_median_min_max() {
        let s = Spread::of(&[3.0, 1.0, 2.0, 10.0]).unwrap();
        assert_eq!((s.median, s.min, s.max), (2.5, 1.0, 10.0));
        assert_eq!(Spread::of(&[]), None);
    }

    #[test]
    fn missing_times_count_as_later_than_any() {
        assert_eq!(time_cell(&[Some(1.0), None, None]), "never (1.0–never)");
        assert_eq!(time_cell(&[Some(1.0), Some(3.0), None]), "3.0 (1.0–never)");
    }

    #[test]
    fn json_round_trips_and_wall_clock_strips() {
        let runs = vec![run("hungarian", 1, Some(50.0)), run("nearest", 1, None)];
        let json = to_json(&runs).unwrap();
        let back: Vec<RunSummary> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, runs);
        let mut other = runs.clone();
        other[0].wall_seconds = 99.0;
        assert_ne!(json, to_json(&other).unwrap());
        assert_eq!(
            strip_wall_clock(&json).unwrap(),
            strip_wall_clock(&to_json(&other).unwrap()).unwrap()
        );
        assert!(json.contains("\"t99\": null"));
    }

    #[test]
    fn markdown_has_a_row_per_strategy_and_ratios() {
        let runs = vec![
            run("nearest", 1, Some(100.0)),
            run("hungarian", 1, Some(50.0)),
            run("hungarian", 2, Some(60.0)),
        ];
        let ctx = ReportContext {
            map: "m.yaml".into(),
            size: (10, 10),
            resolution: 0.05,
            reachable_cells: 50,
            passability: Some(crate::world::Passability {
                robot_radius: 0.2,
                clearance: 0.035,
                free_cells: 80,
                reachable_cells: 60,
                reachable_fraction: 0.75,
                narrowest_passage_m: Some(0.8),
                widest_closed_passage_m: None,
            }),
            robots: 2,
            max_time: 100.0,
            command: "cairn-sim bench".into(),
            images: vec![("coverage.png".into(), "Coverage".into())],
        };
        let md = to_markdown(&runs, &ctx);
        let hung = md.find("| hungarian | 2 |").unwrap();
        let near = md.find("| nearest | 1 |").unwrap();
        assert!(hung < near, "canonical strategy order");
        assert!(md.contains("| hungarian | 1.00 | 0.55 |"), "{md}");
        assert!(md.contains("![Coverage](coverage.png)"));
        assert!(
            md.contains("covers 75.0 % of the map's free cells")
                && md.contains(
                    "on the way: 0.80 m; widest passage into free space it cannot reach: none"
                ),
            "{md}"
        );
        assert!(
            md.contains("| 4 (4–4) | 12 (12–12) |"),
            "stall and flat columns: {md}"
        );
        assert!(!md.contains("measure nothing"));
        let mut pocket = run("hungarian", 3, Some(0.0));
        pocket.t99_bound = Some(0.0);
        let md = to_markdown(&[runs[0].clone(), pocket], &ctx);
        assert!(
            md.contains("**Runs that measure nothing:** with seed(s) 3 "),
            "{md}"
        );
    }
}
