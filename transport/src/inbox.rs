//! Bounded hand-off from zenoh callbacks to a decision loop.
//!
//! zenoh's default subscriber queue blocks zenoh's receive task when it is full, so one slow
//! consumer stalls the whole session. Cairn's subscribers use callbacks that push into an
//! [`Inbox`] instead: `push` never blocks; when the queue is full the new item is dropped and
//! counted as `dropped.<name>.queue_full`, so overload is visible rather than silent.

use tokio::sync::mpsc;

use crate::Counters;

/// The sending half handed to zenoh callbacks.
#[derive(Debug)]
pub struct Inbox<T> {
    tx: mpsc::Sender<T>,
    name: &'static str,
    counters: Counters,
}

impl<T> Clone for Inbox<T> {
    fn clone(&self) -> Self {
        Self {
            tx: self.tx.clone(),
            name: self.name,
            counters: self.counters.clone(),
        }
    }
}

/// A bounded inbox of `capacity` items named `name` in the counters.
pub fn inbox<T>(
    capacity: usize,
    name: &'static str,
    counters: Counters,
) -> (Inbox<T>, mpsc::Receiver<T>) {
    let (tx, rx) = mpsc::channel(capacity.max(1));
    (Inbox { tx, name, counters }, rx)
}

impl<T> Inbox<T> {
    /// Queues `item` without blocking. Returns `false` (and counts it) if it was dropped because
    /// the queue is full or the receiver is gone.
    pub fn push(&self, item: T) -> bool {
        match self.tx.try_send(item) {
            Ok(()) => true,
            Err(mpsc::error::TrySendError::Full(_)) => {
                self.counters
                    .incr(&format!("dropped.{}.queue_full", self.name));
                false
            }
            Err(mpsc::error::TrySendError::Closed(_)) => {
                self.counters.incr(&format!("dropped.{}.closed", self.name));
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drops_and_counts_when_full() {
        let counters = Counters::default();
        let (tx, mut rx) = inbox::<u32>(2, "scan", counters.clone());
        assert!(tx.push(1));
        assert!(tx.push(2));
        assert!(!tx.push(3));
        assert_eq!(counters.get("dropped.scan.queue_full"), 1);
        assert_eq!(rx.try_recv().unwrap(), 1);
        assert_eq!(rx.try_recv().unwrap(), 2);
        drop(rx);
        assert!(!tx.push(4));
        assert_eq!(counters.get("dropped.scan.closed"), 1);
    }
}
