//! A circular bucket queue (Dial / Dinitz) for Dijkstra on grids.
//!
//! Keys are `⌊cost / width⌋` with `width` no larger than the cheapest move. Every cell whose
//! key equals the smallest key in the queue is already final (any improvement would have to
//! come through a move costing at least `width`), so cells of one bucket can be expanded in
//! any order and the result is exact. A push lands at most `span` buckets ahead of the
//! current one, so `span + 1` buckets used circularly suffice, and each push and pop is O(1).

#[derive(Debug)]
pub(crate) struct BucketQueue {
    buckets: Vec<Vec<u32>>,
    /// Absolute key of the bucket being drained.
    current: u64,
    len: usize,
}

impl BucketQueue {
    /// A queue for keys at most `span` ahead of the smallest queued key.
    pub(crate) fn new(span: usize) -> Self {
        Self {
            buckets: (0..span + 1).map(|_| Vec::new()).collect(),
            current: 0,
            len: 0,
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Queues `value` under `key`, which must be at least the current key and at most `span`
    /// ahead of it; keys behind are queued in the current bucket (they can only arise from
    /// rounding and belong to it).
    #[inline]
    pub(crate) fn push(&mut self, key: u64, value: u32) {
        let key = key.max(self.current);
        let n = self.buckets.len() as u64;
        debug_assert!(key - self.current < n, "bucket span exceeded");
        self.buckets[(key % n) as usize].push(value);
        self.len += 1;
    }

    /// Takes a value with the smallest key.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<u32> {
        if self.len == 0 {
            return None;
        }
        let n = self.buckets.len() as u64;
        loop {
            if let Some(v) = self.buckets[(self.current % n) as usize].pop() {
                self.len -= 1;
                return Some(v);
            }
            self.current += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn pops_in_key_order(steps in proptest::collection::vec((0u64..4, 0usize..3), 1..200)) {
            let mut q = BucketQueue::new(4);
            let mut keys = std::collections::BTreeMap::new();
            let mut last = 0u64;
            let mut next_id = 0u32;
            for (ahead, pushes) in steps {
                for _ in 0..pushes {
                    q.push(last + ahead, next_id);
                    keys.insert(next_id, last + ahead);
                    next_id += 1;
                }
                if let Some(v) = q.pop() {
                    let k = keys[&v];
                    proptest::prop_assert!(k >= last);
                    proptest::prop_assert!(keys.values().all(|&o| o >= last));
                    last = k;
                    keys.remove(&v);
                }
            }
            while let Some(v) = q.pop() {
                proptest::prop_assert!(keys[&v] >= last);
                last = keys[&v];
                keys.remove(&v);
            }
            proptest::prop_assert!(q.is_empty() && keys.is_empty());
        }
    }
}
