//! [`ReplayFilter`]: refuses replayed and duplicated messages by their headers without letting a
//! forged header lock a sender out.
//!
//! Each sender (key, sender kind, sender id) has a window over the sequence numbers of each of
//! its recent *incarnations* (a process run, `Header.incarnation`: its start time in
//! microseconds). A message is accepted once per (incarnation, seq), reordering is tolerated
//! within [`REPLAY_WINDOW`] sequence numbers. A header cannot be trusted, so:
//! - an incarnation more than the allowed skew ahead of the receiver's wall clock is refused
//!   ([`Replay::Future`]): `u64::MAX` is never taken;
//! - a run is *established* once [`ESTABLISHED`] of its messages were accepted. A *new*
//!   incarnation older than an established one is refused ([`Replay::Stale`]): a process has
//!   one run at a time, so that is an earlier run's message replayed after a restart. A new
//!   incarnation is taken at most once a [`NEW_INCARNATION_GAP`] per sender: a restart takes
//!   longer than that;
//! - up to [`INCARNATIONS_KEPT`] incarnations are kept side by side, the one accepted least
//!   recently forgotten first (an established run forgotten raises the floor below which new
//!   incarnations are stale). So a forged, higher incarnation replaces neither the real run nor
//!   a real restart after it: one forged message is no established run. A forger must add
//!   incarnations faster than the real sender publishes, and may add one a second, to push it
//!   out: a sender that publishes at least once every `INCARNATIONS_KEPT` seconds on a key is
//!   never locked out.
//!
//! What a header alone cannot tell apart, access control must: a forger who may publish on a
//! sender's key can still send a far-ahead sequence number in the real incarnation, after which
//! the real messages are older than the window (deploy/README.md, security).

use std::collections::BTreeMap;

use cairn_proto::v1;

/// How far back (in sequence numbers) a reordered message is still accepted.
pub const REPLAY_WINDOW: u64 = 128;

/// Incarnations kept per sender and key.
pub const INCARNATIONS_KEPT: usize = 8;

/// Accepted messages after which a run is established.
pub const ESTABLISHED: u64 = 16;

/// Least wall-clock time, seconds, between two new incarnations of one sender.
pub const NEW_INCARNATION_GAP: f64 = 1.0;

/// Largest lead, seconds, of an incarnation (a start time) over the receiver's wall clock: the
/// clock skew tolerated between machines of a fleet.
pub const MAX_CLOCK_SKEW: f64 = 300.0;

/// Whether a coordinator epoch (its start time in milliseconds, or just above the one it
/// remembers) lies beyond the wall clock `now` (UNIX seconds) plus [`MAX_CLOCK_SKEW`]: one no
/// coordinator can have made.
pub fn future_epoch(epoch: u64, now: f64) -> bool {
    epoch as f64 > (now + MAX_CLOCK_SKEW) * 1e3
}

/// Why the replay filter refused a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Replay {
    /// This (incarnation, seq) was accepted before.
    Repeated,
    /// Older than the window, or from an incarnation older than the sender's kept ones.
    Stale,
    /// An incarnation from the future: beyond the receiver's clock plus [`MAX_CLOCK_SKEW`], or a
    /// second new incarnation within [`NEW_INCARNATION_GAP`].
    Future,
}

#[derive(Debug)]
struct Window {
    top: u64,
    /// Bit `i` set: `top - i` was seen.
    seen: u128,
    /// Wall-clock seconds of the last message accepted.
    used: f64,
    /// Messages accepted.
    accepted: u64,
}

#[derive(Debug, Default)]
struct Sender {
    runs: BTreeMap<u64, Window>,
    /// Wall-clock seconds a new incarnation was last taken.
    last_new: Option<f64>,
    /// The highest established incarnation forgotten: new incarnations must be above it.
    floor: Option<u64>,
}

/// See the module docs.
#[derive(Debug, Default)]
pub struct ReplayFilter {
    senders: BTreeMap<(String, i32, u32), Sender>,
}

impl ReplayFilter {
    /// Checks and records the header of a message that arrived on `key` at wall-clock time `now`
    /// (UNIX seconds).
    pub fn check(&mut self, key: &str, h: &v1::Header, now: f64) -> Result<(), Replay> {
        if h.incarnation as f64 > (now + MAX_CLOCK_SKEW) * 1e6 {
            return Err(Replay::Future);
        }
        let sender = self
            .senders
            .entry((key.to_owned(), h.sender_kind, h.sender_id))
            .or_default();
        let Some(w) = sender.runs.get_mut(&h.incarnation) else {
            let newest_established = sender
                .runs
                .iter()
                .rev()
                .find(|(_, w)| w.accepted >= ESTABLISHED)
                .map(|(&i, _)| i);
            if newest_established
                .into_iter()
                .chain(sender.floor)
                .any(|i| h.incarnation < i)
            {
                return Err(Replay::Stale);
            }
            if !sender.runs.is_empty()
                && sender
                    .last_new
                    .is_some_and(|t| now - t < NEW_INCARNATION_GAP)
            {
                return Err(Replay::Future);
            }
            if sender.runs.len() >= INCARNATIONS_KEPT
                && let Some(lru) = sender
                    .runs
                    .iter()
                    .min_by(|a, b| a.1.used.total_cmp(&b.1.used))
                    .map(|(&i, _)| i)
                && let Some(gone) = sender.runs.remove(&lru)
                && gone.accepted >= ESTABLISHED
            {
                sender.floor = sender.floor.max(Some(lru));
            }
            sender.runs.insert(
                h.incarnation,
                Window {
                    top: h.seq,
                    seen: 1,
                    used: now,
                    accepted: 1,
                },
            );
            sender.last_new = Some(now);
            return Ok(());
        };
        if h.seq > w.top {
            let shift = h.seq - w.top;
            w.seen = if shift >= 128 { 0 } else { w.seen << shift } | 1;
            w.top = h.seq;
            w.used = now;
            w.accepted += 1;
            return Ok(());
        }
        let back = w.top - h.seq;
        if back >= REPLAY_WINDOW {
            return Err(Replay::Stale);
        }
        let bit = 1u128 << back;
        if w.seen & bit != 0 {
            return Err(Replay::Repeated);
        }
        w.seen |= bit;
        w.used = now;
        w.accepted += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_proto::v1::SenderKind;

    /// Wall-clock "now" of the tests, UNIX seconds.
    const NOW: f64 = 1.8e9;

    fn h(inc: u64, seq: u64) -> v1::Header {
        v1::Header::new(SenderKind::Robot, 1, seq, 0.0).with_incarnation(inc)
    }

    #[test]
    fn replays_and_stale_incarnations_are_refused_reordering_is_not() {
        let mut f = ReplayFilter::default();
        let k = "cairn/f/robot/1/bid";
        let mut t = NOW;
        let mut check = |inc, seq| {
            t += 0.1;
            f.check(k, &h(inc, seq), t)
        };
        for seq in 0..10 {
            assert_eq!(check(5, seq), Ok(()));
        }
        assert_eq!(check(5, 10), Ok(()));
        for seq in 13..20 {
            assert_eq!(check(5, seq), Ok(()));
        }
        assert_eq!(check(5, 12), Ok(()));
        assert_eq!(check(5, 11), Ok(())); // reordered
        assert_eq!(check(5, 11), Err(Replay::Repeated));
        assert_eq!(check(5, 10), Err(Replay::Repeated));
        assert_eq!(check(5, 500), Ok(()));
        assert_eq!(check(5, 300), Err(Replay::Stale));
        assert_eq!(check(4, 501), Err(Replay::Stale)); // an older process, run 5 established
        t += 2.0;
        assert_eq!(f.check(k, &h(6, 1), t), Ok(())); // a restart
        // The old run's messages are still judged by its window: replays are refused.
        assert_eq!(f.check(k, &h(5, 500), t), Err(Replay::Repeated));
        // Other keys and senders have their own windows.
        assert_eq!(f.check("cairn/f/robot/1/pose", &h(5, 10), t), Ok(()));
    }

    #[test]
    fn epochs_from_the_future() {
        assert!(future_epoch(u64::MAX, NOW));
        assert!(!future_epoch((NOW * 1e3) as u64, NOW));
        assert!(!future_epoch(1, NOW));
        assert!(future_epoch(
            ((NOW + MAX_CLOCK_SKEW + 1.0) * 1e3) as u64,
            NOW
        ));
    }

    #[test]
    fn a_forged_incarnation_does_not_lock_the_sender_out() {
        let mut f = ReplayFilter::default();
        let k = "cairn/f/robot/1/bid";
        let real = (NOW * 1e6) as u64 - 5_000_000;
        assert_eq!(f.check(k, &h(real, 1), NOW), Ok(()));
        // The largest incarnation there is: from the future.
        assert_eq!(f.check(k, &h(u64::MAX, 1), NOW), Err(Replay::Future));
        // One just inside the skew is taken, but the real sender goes on.
        let forged = ((NOW + MAX_CLOCK_SKEW - 1.0) * 1e6) as u64;
        assert_eq!(f.check(k, &h(forged, 1), NOW + 1.1), Ok(()));
        assert_eq!(f.check(k, &h(real, 2), NOW + 1.2), Ok(()));
        // Forgeries every 0.5 s, the real sender as often: it is never pushed out.
        let mut t = NOW + 1.2;
        let mut refused = 0;
        for i in 0..100u64 {
            t += 0.5;
            if f.check(k, &h(forged + 1 + i, 1), t).is_err() {
                refused += 1;
            }
            assert_eq!(f.check(k, &h(real, 3 + i), t), Ok(()), "message {i}");
        }
        // Every second forgery came within a second of the one before.
        assert_eq!(refused, 50);
        // The real sender restarts (a new, higher incarnation than its run, lower than the
        // forged ones): taken.
        let restart = real + 60_000_000;
        assert_eq!(f.check(k, &h(restart, 1), t + 1.0), Ok(()));
        // Its old run's messages after the restart are judged by the old window.
        assert_eq!(f.check(k, &h(real, 3), t + 1.1), Err(Replay::Repeated));
    }
}
