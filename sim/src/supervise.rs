//! Supervision of the live system's processes, shared by `cairn-sim demo`, `cairn-sim faults`
//! and the multi-process tests in `tests/`.
//!
//! A [`Supervisor`] starts named processes, each with its log (stdout and stderr together) in
//! one folder; notices the ones that exit before anyone asked them to ([`Supervisor::poll`]);
//! stops them with SIGINT, a deadline, and SIGKILL after it ([`Supervisor::stop_all`]); kills
//! and restarts one by name (a restart is a new *incarnation*, `agent-2.r1`, with its own log
//! and metrics file); and keeps every incarnation's [`Exit`]. [`fleet`] starts the coordinator,
//! the agents and the world with the config files it writes for them.
//!
//! Readiness is machine-readable: once up, the daemons print one line on stdout,
//! `CAIRN_READY {"role":"coordinator","epoch":N}`, `CAIRN_READY {"role":"agent","robot":N}` or
//! `CAIRN_READY {"role":"view","url":"http://…/"}`
//! ([`READY_PREFIX`], [`Ready`]), and [`Supervisor::ready`] waits for it in the process's log.

use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use serde::Deserialize;
use tokio::process::{Child, Command};

pub mod fleet;

pub use fleet::{Binaries, FleetLaunch, Router, WorldRun, find_bin, free_port};

/// How a daemon's ready line starts; the rest of the line is JSON ([`Ready`]). The daemons
/// spell it out themselves (they cannot depend on this crate): keep them in step.
pub const READY_PREFIX: &str = "CAIRN_READY ";

/// A daemon's ready line: it has its zenoh session, subscriptions and liveliness token.
#[derive(Debug, Clone, PartialEq, Eq, Deserialize)]
pub struct Ready {
    /// `coordinator` or `agent`.
    pub role: String,
    /// The coordinator's epoch (every assignment it publishes carries it).
    #[serde(default)]
    pub epoch: Option<u64>,
    /// The agent's robot id.
    #[serde(default)]
    pub robot: Option<u32>,
    /// `cairn-view`'s page.
    #[serde(default)]
    pub url: Option<String>,
}

/// What to run for one supervised process.
#[derive(Debug, Clone)]
pub struct Spec {
    /// The executable.
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<String>,
    /// If set, each incarnation also gets `--metrics-out DIR/<incarnation>.json`, so a restart
    /// does not overwrite the counters its predecessor wrote.
    pub metrics_dir: Option<PathBuf>,
}

/// How a process ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ending {
    /// It exited before anyone asked it to stop.
    Early(ExitStatus),
    /// It exited after SIGINT.
    Stopped(ExitStatus),
    /// It did not exit within this long of SIGINT and was killed.
    Overdue(Duration),
    /// Killed with SIGKILL on request ([`Supervisor::kill`]).
    Killed,
    /// Waiting for it failed (the error).
    Lost(String),
}

/// The end of one incarnation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Exit {
    /// The incarnation's name (`agent-2`, `agent-2.r1`, …).
    pub name: String,
    /// How it ended.
    pub ending: Ending,
}

impl Exit {
    /// Its exit status, if it exited by itself or after SIGINT.
    pub fn status(&self) -> Option<ExitStatus> {
        match self.ending {
            Ending::Early(s) | Ending::Stopped(s) => Some(s),
            _ => None,
        }
    }

    /// Whether it exited with status 0 (by itself or after SIGINT).
    pub fn success(&self) -> bool {
        self.status().is_some_and(|s| s.success())
    }

    /// Whether it exited with status 0 after SIGINT: the clean shutdown of a daemon.
    pub fn stopped_cleanly(&self) -> bool {
        matches!(self.ending, Ending::Stopped(s) if s.success())
    }

    /// For a process meant to end by itself (the world): what went wrong, if anything.
    pub fn finish_problem(&self) -> Option<String> {
        match self.ending {
            Ending::Early(s) | Ending::Stopped(s) if s.success() => None,
            Ending::Early(s) | Ending::Stopped(s) => Some(format!("{} exited with {s}", self.name)),
            _ => Some(self.to_string()),
        }
    }
}

impl std::fmt::Display for Exit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = &self.name;
        match &self.ending {
            Ending::Early(s) => write!(f, "{name} exited early with {s}"),
            Ending::Stopped(s) => write!(f, "{name} exited with {s}"),
            Ending::Overdue(limit) => write!(
                f,
                "{name} did not stop within {limit:?} of SIGINT and was killed"
            ),
            Ending::Killed => write!(f, "{name} was killed (SIGKILL)"),
            Ending::Lost(e) => write!(f, "{name}: {e}"),
        }
    }
}

/// One supervised process and its incarnations.
#[derive(Debug)]
struct Slot {
    /// The name it was spawned under.
    base: String,
    spec: Spec,
    /// Every incarnation started, first to current.
    names: Vec<String>,
    /// The current incarnation while it runs.
    child: Option<Child>,
    /// SIGINT was sent to the current incarnation: its exit is a stop, not an early exit.
    stopping: bool,
}

impl Slot {
    fn current(&self) -> &str {
        self.names.last().map_or(&self.base, String::as_str)
    }
}

/// Starts, watches, stops and restarts named processes; see the module docs.
///
/// Children are killed when the supervisor is dropped (a test that fails half-way leaves no
/// process behind).
#[derive(Debug)]
pub struct Supervisor {
    logs: PathBuf,
    slots: Vec<Slot>,
    exits: Vec<Exit>,
}

impl Supervisor {
    /// A supervisor writing logs to `logs` (created if missing).
    pub fn new(logs: impl Into<PathBuf>) -> anyhow::Result<Self> {
        let logs = logs.into();
        std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
        Ok(Self {
            logs,
            slots: Vec::new(),
            exits: Vec::new(),
        })
    }

    /// The log folder.
    pub fn logs(&self) -> &Path {
        &self.logs
    }

    /// The log of incarnation `name`: `LOGS/<name>.log`.
    pub fn log_path(&self, name: &str) -> PathBuf {
        self.logs.join(format!("{name}.log"))
    }

    /// Starts `spec` under `name` (its first incarnation, logging to `LOGS/<name>.log`).
    pub fn spawn(&mut self, name: &str, spec: Spec) -> anyhow::Result<()> {
        if self.slots.iter().any(|s| s.base == name) {
            bail!("a process named {name} was already started (restart it instead)");
        }
        self.slots.push(Slot {
            base: name.to_owned(),
            spec,
            names: Vec::new(),
            child: None,
            stopping: false,
        });
        self.start(self.slots.len() - 1)
    }

    /// Starts the next incarnation of slot `i` (`base`, then `base.r1`, `base.r2`, …).
    fn start(&mut self, i: usize) -> anyhow::Result<()> {
        let slot = &self.slots[i];
        let n = slot.names.len();
        let name = if n == 0 {
            slot.base.clone()
        } else {
            format!("{}.r{n}", slot.base)
        };
        let mut args = slot.spec.args.clone();
        if let Some(dir) = &slot.spec.metrics_dir {
            args.push("--metrics-out".into());
            args.push(dir.join(format!("{name}.json")).display().to_string());
        }
        let log_path = self.log_path(&name);
        let log = std::fs::File::create(&log_path)
            .with_context(|| format!("creating {}", log_path.display()))?;
        let err = log
            .try_clone()
            .with_context(|| format!("sharing {}", log_path.display()))?;
        let program = &slot.spec.program;
        let child = Command::new(program)
            .args(&args)
            .stdin(Stdio::null())
            .stdout(Stdio::from(log))
            .stderr(Stdio::from(err))
            .env(
                "RUST_LOG",
                std::env::var("RUST_LOG").unwrap_or_else(|_| "info,zenoh=warn".into()),
            )
            .kill_on_drop(true)
            .spawn()
            .with_context(|| format!("starting {} as {name}", program.display()))?;
        let slot = &mut self.slots[i];
        slot.names.push(name);
        slot.child = Some(child);
        slot.stopping = false;
        Ok(())
    }

    fn slot(&self, name: &str) -> anyhow::Result<usize> {
        self.slots
            .iter()
            .position(|s| s.base == name)
            .ok_or_else(|| anyhow::anyhow!("no process named {name} was started"))
    }

    /// Ends the current incarnation of slot `i` as `ending` and records it.
    fn record(&mut self, i: usize, ending: Ending) -> Exit {
        let slot = &mut self.slots[i];
        slot.child = None;
        let exit = Exit {
            name: slot.current().to_owned(),
            ending,
        };
        self.exits.push(exit.clone());
        exit
    }

    /// How an exit of slot `i` with `status` counts: early unless it was asked to stop.
    fn ending_of(&self, i: usize, status: std::io::Result<ExitStatus>) -> Ending {
        match status {
            Ok(s) if self.slots[i].stopping => Ending::Stopped(s),
            Ok(s) => Ending::Early(s),
            Err(e) => Ending::Lost(e.to_string()),
        }
    }

    /// Records slot `i`'s exit if its current incarnation has exited.
    fn reap(&mut self, i: usize) -> Option<Exit> {
        let status = self.slots[i].child.as_mut()?.try_wait().transpose()?;
        let ending = self.ending_of(i, status);
        Some(self.record(i, ending))
    }

    /// Whether the current incarnation of `name` is running (as far as the last look knew).
    pub fn is_running(&self, name: &str) -> bool {
        self.slots
            .iter()
            .any(|s| s.base == name && s.child.is_some())
    }

    /// The process id of the current incarnation of `name`, while it runs.
    pub fn pid(&self, name: &str) -> Option<u32> {
        let slot = self.slots.iter().find(|s| s.base == name)?;
        slot.child.as_ref()?.id()
    }

    /// The names of every incarnation of `name` started so far (empty if none).
    pub fn incarnations(&self, name: &str) -> &[String] {
        self.slots
            .iter()
            .find(|s| s.base == name)
            .map_or(&[], |s| s.names.as_slice())
    }

    /// The names of every incarnation of every process, in start order per process.
    pub fn all_incarnations(&self) -> Vec<String> {
        self.slots.iter().flat_map(|s| s.names.clone()).collect()
    }

    /// Every incarnation that has ended, in the order their ends were seen.
    pub fn exits(&self) -> &[Exit] {
        &self.exits
    }

    /// The processes that exited since the last look (without waiting).
    pub fn poll(&mut self) -> Vec<Exit> {
        (0..self.slots.len()).filter_map(|i| self.reap(i)).collect()
    }

    /// Waits until the current incarnation of `name` exits; `None` at once if it is not running.
    /// Cancel-safe (usable in `select!`): nothing is recorded until it has exited.
    pub async fn wait(&mut self, name: &str) -> Option<Exit> {
        let i = self.slot(name).ok()?;
        let status = self.slots[i].child.as_mut()?.wait().await;
        let ending = self.ending_of(i, status);
        Some(self.record(i, ending))
    }

    /// Kills the current incarnation of `name` with SIGKILL (a crash, as a fault plan orders)
    /// and waits for it. Returns the incarnation's name, or `None` if it was not running.
    pub async fn kill(&mut self, name: &str) -> Option<String> {
        let i = self.slot(name).ok()?;
        let child = self.slots[i].child.as_mut()?;
        let ending = match child.kill().await {
            Ok(()) => Ending::Killed,
            Err(e) => Ending::Lost(format!("killing: {e}")),
        };
        Some(self.record(i, ending).name)
    }

    /// Stops `name` with SIGINT, waits up to `grace`, then kills it. `None` if it was not
    /// running.
    pub async fn stop(&mut self, name: &str, grace: Duration) -> Option<Exit> {
        let i = self.slot(name).ok()?;
        self.stop_slots(&[i], grace).await.pop()
    }

    /// Stops every running process: SIGINT to all, then one deadline `grace` away, then SIGKILL
    /// for those still up. Returns their exits in start order (one that had already exited by
    /// itself shows as [`Ending::Early`]).
    pub async fn stop_all(&mut self, grace: Duration) -> Vec<Exit> {
        let all: Vec<usize> = (0..self.slots.len()).collect();
        self.stop_slots(&all, grace).await
    }

    async fn stop_slots(&mut self, slots: &[usize], grace: Duration) -> Vec<Exit> {
        let deadline = Instant::now() + grace;
        let mut out: Vec<(usize, Exit)> = Vec::new();
        for &i in slots {
            // One that is gone already did not go because of our signal.
            if let Some(exit) = self.reap(i) {
                out.push((i, exit));
                continue;
            }
            let slot = &mut self.slots[i];
            let Some(pid) = slot.child.as_ref().and_then(Child::id) else {
                continue;
            };
            slot.stopping = true;
            interrupt(pid);
        }
        for &i in slots {
            let Some(child) = self.slots[i].child.as_mut() else {
                continue;
            };
            let left = deadline.saturating_duration_since(Instant::now());
            let ending = match tokio::time::timeout(left, child.wait()).await {
                Ok(status) => self.ending_of(i, status),
                Err(_) => {
                    if let Err(e) = child.kill().await {
                        tracing::warn!("killing {}: {e}", self.slots[i].current());
                    }
                    Ending::Overdue(grace)
                }
            };
            out.push((i, self.record(i, ending)));
        }
        out.sort_by_key(|(i, _)| *i);
        out.into_iter().map(|(_, e)| e).collect()
    }

    /// Starts the next incarnation of `name`; if the current one still runs, it is stopped
    /// first as [`Supervisor::stop`] does, and its exit returned.
    pub async fn restart(&mut self, name: &str, grace: Duration) -> anyhow::Result<Option<Exit>> {
        let i = self.slot(name)?;
        let old = if self.slots[i].child.is_some() {
            self.stop_slots(&[i], grace).await.pop()
        } else {
            None
        };
        self.start(i)?;
        Ok(old)
    }

    /// Waits up to `limit` for the current incarnation of `name` to print its ready line
    /// ([`READY_PREFIX`]) and returns it. Fails if the process exits first or the time is up.
    pub async fn ready(&mut self, name: &str, limit: Duration) -> anyhow::Result<Ready> {
        let i = self.slot(name)?;
        let log = self.log_path(self.slots[i].current());
        let deadline = Instant::now() + limit;
        let mut look = tokio::time::interval(Duration::from_millis(50));
        loop {
            look.tick().await;
            // Only whole lines: the daemon may be half-way through writing one.
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            let line = text
                .split_inclusive('\n')
                .filter_map(|l| l.strip_suffix('\n'))
                .find_map(|l| l.strip_prefix(READY_PREFIX));
            if let Some(json) = line {
                return serde_json::from_str(json)
                    .with_context(|| format!("{name}'s ready line {json:?}"));
            }
            if let Some(exit) = self.reap(i) {
                bail!("{exit} before it was ready (log: {})", log.display());
            }
            if Instant::now() >= deadline {
                bail!(
                    "{name} printed no ready line within {limit:?} (log: {})",
                    log.display()
                );
            }
        }
    }
}

/// Sends SIGINT to `pid`.
fn interrupt(pid: u32) {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return;
    };
    // SAFETY: kill(2) with a pid we own and a valid signal number has no memory effects.
    unsafe {
        libc::kill(pid, libc::SIGINT);
    }
}

#[cfg(test)]
mod tests;
