//! Named counters a process exposes in its status and logs: inputs rejected by reason, samples
//! dropped because a queue was full, and so on.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, PoisonError};

/// A cheaply clonable set of named monotonic counters. Names are dotted paths such as
/// `rejected.bid.non_finite` or `dropped.scan.queue_full`. Iteration is sorted by name.
#[derive(Debug, Clone, Default)]
pub struct Counters(Arc<Mutex<BTreeMap<String, u64>>>);

impl Counters {
    /// Adds one to `name`.
    pub fn incr(&self, name: &str) {
        self.add(name, 1);
    }

    /// Adds `n` to `name`.
    pub fn add(&self, name: &str, n: u64) {
        // A poisoned lock only means another thread panicked mid-increment; the map is still
        // a valid map, so keep counting rather than lose the figures.
        let mut m = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        *m.entry(name.to_owned()).or_insert(0) += n;
    }

    /// The current value of `name` (0 if never counted).
    pub fn get(&self, name: &str) -> u64 {
        let m = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        m.get(name).copied().unwrap_or(0)
    }

    /// A copy of every counter.
    pub fn snapshot(&self) -> BTreeMap<String, u64> {
        self.0
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The sum of all counters whose name starts with `prefix`.
    pub fn total(&self, prefix: &str) -> u64 {
        let m = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        m.range(prefix.to_owned()..)
            .take_while(|(k, _)| k.starts_with(prefix))
            .map(|(_, v)| v)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_totals() {
        let c = Counters::default();
        c.incr("rejected.bid.non_finite");
        c.add("rejected.bid.oversized", 2);
        c.incr("dropped.scan.queue_full");
        assert_eq!(c.get("rejected.bid.oversized"), 2);
        assert_eq!(c.total("rejected."), 3);
        assert_eq!(c.total("dropped."), 1);
        assert_eq!(c.get("nothing"), 0);
        let keys: Vec<_> = c.snapshot().into_keys().collect();
        assert_eq!(keys[0], "dropped.scan.queue_full");
    }
}
