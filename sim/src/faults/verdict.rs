//! The verdict of a fault run (`DIR/verdict.json`) and the plan's expectations checked
//! against it.

use std::collections::BTreeMap;

use cairn_faults::FaultPlan;
use serde::Serialize;

/// One expectation of the plan and how it came out.
#[derive(Debug, Clone, Serialize)]
pub struct Expectation {
    /// The plan's key, e.g. `min_coverage`.
    pub name: String,
    /// What the plan asked for.
    pub expected: serde_json::Value,
    /// What the run measured (`null`: not measurable, which fails).
    pub actual: serde_json::Value,
    /// Whether it held.
    pub pass: bool,
}

/// Hostile traffic sent and counted.
#[derive(Debug, Clone, Default, Serialize)]
pub struct HostileReport {
    /// Messages sent, by attack.
    pub sent: BTreeMap<String, u64>,
    /// Attacks skipped because nothing suitable had been seen on the key yet (or, for
    /// `spoofed`, because the key names no robot).
    pub skipped: BTreeMap<String, u64>,
    /// For each process that subscribes to an attacked key: hostile messages it should have
    /// rejected, and the rejections of those message kinds it counted.
    pub per_process: BTreeMap<String, HostileCount>,
    /// The same per process and `<Kind>.<reason>`: the hostile messages it should have rejected
    /// for that reason, and its `rejected.<Kind>.<reason>` counter. Reasons no attack explains
    /// appear with `expected` 0: genuine messages of an attacked kind that were refused.
    pub per_reason: BTreeMap<String, BTreeMap<String, HostileCount>>,
    /// Sessions of their own (`--secure`): rogue and impostor.
    pub sessions: SessionReport,
}

/// See [`HostileReport::sessions`].
#[derive(Debug, Clone, Default, Serialize)]
pub struct SessionReport {
    /// `rogue_session` attempts to join without credentials.
    pub rogue_attempted: u64,
    /// Those the router let in.
    pub rogue_admitted: u64,
    /// `wrong_identity` messages published.
    pub wrong_identity_sent: u64,
    /// Those the referee saw arrive (the router should have dropped them all).
    pub wrong_identity_leaked: u64,
}

/// See [`HostileReport::per_process`].
#[derive(Debug, Clone, Default, Serialize)]
pub struct HostileCount {
    /// Hostile messages on keys the process subscribes to.
    pub expected: u64,
    /// Its `rejected.<kind>.*` counters for those kinds.
    pub counted: u64,
}

/// `DIR/verdict.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// The plan's name.
    pub plan: String,
    /// Final coverage of the reachable free cells.
    pub coverage: f64,
    /// Sim seconds to 99 % coverage (`null`: never).
    pub t99: Option<f64>,
    /// Sim seconds the run lasted.
    pub sim_seconds: f64,
    /// Rounds in which two robots received the same target although the round had at least as
    /// many distinct targets as assigned robots (while a coordinator was up).
    pub double_assignments: u64,
    /// Assignment rounds the observer saw.
    pub rounds_seen: u64,
    /// Fraction of the cells known to any live agent on which every live agent's merged map
    /// agrees (free / occupied / unknown), pulled through `map/pull` when the world ended.
    pub map_agreement: Option<f64>,
    /// Cells compared for `map_agreement`.
    pub map_cells: u64,
    /// Per process (`coordinator`, `agent-2`, `agent-2.r1` for its first restart, …): the
    /// `rejected.<reason>` counters at its clean shutdown, or, for a killed process, in the last
    /// snapshot it left (at most a second before its death).
    pub rejected_inputs: BTreeMap<String, BTreeMap<String, u64>>,
    /// The processes whose metrics come from a clean shutdown (the others' are snapshots).
    pub clean_shutdowns: Vec<String>,
    /// Per agent never killed: velocity commands sent per sim second of the run.
    pub control_rate: BTreeMap<String, f64>,
    /// Per daemon still running at the end: its peak resident memory (`VmHWM`), MB.
    pub peak_rss_mb: BTreeMap<String, f64>,
    /// Rounds that assigned a target to a robot outside the fleet.
    pub phantom_assignments: u64,
    /// Processes that exited abnormally or logged a panic, not counting the plan's kills.
    pub crashes: Vec<String>,
    /// For each killed robot: sim seconds from its death to the first round that no longer
    /// assigns it (its target released for the others); `null` if no such round came.
    pub reassign_latency_s: BTreeMap<String, Option<f64>>,
    /// For each partition that healed: sim seconds from the heal until every live agent held
    /// every tile version its live peers had published at the heal (`null`: never).
    pub heal_sync_s: Vec<Option<f64>>,
    /// Hostile traffic.
    pub hostile: HostileReport,
    /// The plan's expectations.
    pub expectations: Vec<Expectation>,
    /// Whether every expectation passed.
    pub pass: bool,
    /// Wall seconds.
    pub wall_seconds: f64,
}

/// Checks the plan's expectations against the verdict's measurements.
pub(super) fn evaluate(plan: &FaultPlan, v: &Verdict) -> Vec<Expectation> {
    let e = &plan.expect;
    let mut out = Vec::new();
    let mut push = |name: &str, expected: serde_json::Value, actual: serde_json::Value, pass| {
        out.push(Expectation {
            name: name.into(),
            expected,
            actual,
            pass,
        });
    };
    if let Some(m) = e.min_coverage {
        push("min_coverage", m.into(), v.coverage.into(), v.coverage >= m);
    }
    if let Some(m) = e.max_t99 {
        push(
            "max_t99",
            m.into(),
            v.t99.into(),
            v.t99.is_some_and(|t| t <= m),
        );
    }
    if let Some(m) = e.max_double_assignments {
        push(
            "max_double_assignments",
            m.into(),
            v.double_assignments.into(),
            v.double_assignments <= m,
        );
    }
    if let Some(m) = e.min_map_agreement {
        push(
            "min_map_agreement",
            m.into(),
            v.map_agreement.into(),
            v.map_agreement.is_some_and(|a| a >= m),
        );
    }
    // A latency bound holds when there were latencies and each one happened within it.
    let mut latency_bound = |name: &str, bound: Option<f64>, latencies: Vec<Option<f64>>| {
        if let Some(m) = bound {
            let worst = latencies
                .iter()
                .try_fold(0.0_f64, |w, l| l.map(|l| w.max(l)));
            let held = !latencies.is_empty() && worst.is_some_and(|w| w <= m);
            push(name, m.into(), worst.into(), held);
        }
    };
    latency_bound(
        "max_reassign_latency",
        e.max_reassign_latency,
        v.reassign_latency_s.values().copied().collect(),
    );
    latency_bound("max_heal_sync", e.max_heal_sync, v.heal_sync_s.clone());
    if let Some(m) = e.max_crashes {
        let n = v.crashes.len() as u64;
        push("max_crashes", m.into(), n.into(), n <= m);
    }
    if let Some(want) = e.hostile_counted {
        let sent: u64 = v.hostile.sent.values().sum();
        let all = !v.hostile.per_process.is_empty()
            && v.hostile
                .per_process
                .values()
                .all(|c| c.counted >= c.expected);
        push(
            "hostile_counted",
            want.into(),
            serde_json::json!({ "sent": sent, "all_counted": all }),
            (sent > 0 && all) == want,
        );
    }
    if let Some(want) = e.hostile_exact {
        let wrong: Vec<String> = v
            .hostile
            .per_reason
            .iter()
            .flat_map(|(p, m)| {
                m.iter()
                    .filter(|(_, c)| c.counted != c.expected)
                    .map(move |(r, c)| format!("{p} {r}: {} of {}", c.counted, c.expected))
            })
            .collect();
        let sent: u64 = v.hostile.sent.values().sum();
        push(
            "hostile_exact",
            want.into(),
            serde_json::json!({ "sent": sent, "mismatches": wrong }),
            (sent > 0 && !v.hostile.per_reason.is_empty() && wrong.is_empty()) == want,
        );
    }
    if let Some(m) = e.max_phantom_assignments {
        push(
            "max_phantom_assignments",
            m.into(),
            v.phantom_assignments.into(),
            v.phantom_assignments <= m,
        );
    }
    if let Some(m) = e.min_control_rate {
        let worst = v.control_rate.values().copied().reduce(f64::min);
        push(
            "min_control_rate",
            m.into(),
            worst.into(),
            worst.is_some_and(|w| w >= m),
        );
    }
    if let Some(want) = e.identities_hold {
        let s = &v.hostile.sessions;
        let attempted = s.rogue_attempted + s.wrong_identity_sent;
        let held = attempted > 0 && s.rogue_admitted == 0 && s.wrong_identity_leaked == 0;
        push(
            "identities_hold",
            want.into(),
            serde_json::to_value(s).unwrap_or_default(),
            held == want,
        );
    }
    if let Some(m) = e.max_peak_rss_mb {
        let worst = v.peak_rss_mb.values().copied().reduce(f64::max);
        push(
            "max_peak_rss_mb",
            m.into(),
            worst.into(),
            worst.is_some_and(|w| w <= m),
        );
    }
    out
}
