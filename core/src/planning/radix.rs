//! A radix heap: a monotone priority queue for Dijkstra.
//!
//! Dijkstra only ever pushes keys at least as large as the last popped one, which lets a radix
//! heap replace a binary heap: a key goes into the bucket named by the highest bit in which it
//! differs from the last popped key, and a bucket is only redistributed when it becomes the
//! smallest. Non-negative `f64` values order like their bit patterns, so costs are used as keys
//! directly. Each key is moved at most 64 times, usually far fewer.

#[derive(Debug)]
pub(crate) struct RadixHeap {
    buckets: Vec<Vec<(u64, u32)>>,
    last: u64,
    len: usize,
}

#[inline]
fn bucket_of(key: u64, last: u64) -> usize {
    (64 - (key ^ last).leading_zeros()) as usize
}

impl RadixHeap {
    pub(crate) fn new() -> Self {
        Self {
            buckets: (0..65).map(|_| Vec::new()).collect(),
            last: 0,
            len: 0,
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Pushes a non-negative cost. Costs below the last popped one are clamped up to it, which
    /// cannot happen in Dijkstra (costs only grow along a path) but keeps the heap well-formed.
    #[inline]
    pub(crate) fn push(&mut self, cost: f64, value: u32) {
        let key = cost.to_bits().max(self.last);
        self.buckets[bucket_of(key, self.last)].push((key, value));
        self.len += 1;
    }

    /// Pops an entry with the smallest cost.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<(f64, u32)> {
        if self.len == 0 {
            return None;
        }
        if self.buckets[0].is_empty() {
            let i = self.buckets.iter().position(|b| !b.is_empty())?;
            let moved = std::mem::take(&mut self.buckets[i]);
            let new_last = moved.iter().map(|e| e.0).min()?;
            self.last = new_last;
            for e in &moved {
                self.buckets[bucket_of(e.0, new_last)].push(*e);
            }
            // Hand the (now empty) allocation back so the bucket does not regrow from zero.
            let mut moved = moved;
            moved.clear();
            if self.buckets[i].is_empty() {
                self.buckets[i] = moved;
            }
        }
        let (key, value) = self.buckets[0].pop()?;
        self.len -= 1;
        Some((f64::from_bits(key), value))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        #[test]
        fn pops_in_order_under_monotone_pushes(incs in proptest::collection::vec((0.0f64..10.0, 0usize..4), 1..200)) {
            let mut h = RadixHeap::new();
            let mut reference: Vec<f64> = Vec::new();
            let mut last = 0.0f64;
            let mut popped = Vec::new();
            for (i, &(inc, pushes)) in incs.iter().enumerate() {
                for k in 0..pushes {
                    let c = last + inc * (k as f64 + 1.0);
                    h.push(c, i as u32);
                    reference.push(c);
                }
                if let Some((c, _)) = h.pop() {
                    proptest::prop_assert!(c >= last);
                    last = c;
                    popped.push(c);
                }
            }
            while let Some((c, _)) = h.pop() {
                proptest::prop_assert!(c >= last);
                last = c;
                popped.push(c);
            }
            proptest::prop_assert!(h.is_empty());
            reference.sort_by(f64::total_cmp);
            popped.sort_by(f64::total_cmp);
            proptest::prop_assert_eq!(popped, reference);
        }
    }
}
