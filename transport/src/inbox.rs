//! Bounded hand-off from zenoh callbacks to a decision loop.
//!
//! zenoh's default subscriber queue blocks zenoh's receive task when it is full, so one slow
//! consumer stalls the whole session. Cairn's subscribers use callbacks that push into an
//! [`Inbox`] instead: `push` never blocks; when the queue is full the new item is dropped and
//! counted as `dropped.<name>.queue_full`, so overload is visible rather than silent.
//!
//! An inbox is bounded in items and, if made with [`inbox_bytes`], in bytes: the payload sizes
//! of what it holds (a queue of 8,192 tiles of 160 KiB would be 1.3 GB). An item that would
//! take it over its byte budget is dropped and counted as `dropped.<name>.bytes_full`.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use tokio::sync::mpsc;

use crate::Counters;

/// The sending half handed to zenoh callbacks.
#[derive(Debug)]
pub struct Inbox<T> {
    tx: mpsc::Sender<(T, usize)>,
    name: &'static str,
    counters: Counters,
    bytes: Arc<AtomicUsize>,
    max_bytes: usize,
}

impl<T> Clone for Inbox<T> {
    fn clone(&self) -> Self {
        Self {
            tx: self.tx.clone(),
            name: self.name,
            counters: self.counters.clone(),
            bytes: self.bytes.clone(),
            max_bytes: self.max_bytes,
        }
    }
}

/// The receiving half, for the decision loop.
#[derive(Debug)]
pub struct InboxReceiver<T> {
    rx: mpsc::Receiver<(T, usize)>,
    bytes: Arc<AtomicUsize>,
}

impl<T> InboxReceiver<T> {
    /// The next item; `None` once every sender is gone and the queue is empty.
    pub async fn recv(&mut self) -> Option<T> {
        let (item, n) = self.rx.recv().await?;
        self.bytes.fetch_sub(n, Ordering::Relaxed);
        Some(item)
    }

    /// The next item if one is queued.
    pub fn try_recv(&mut self) -> Result<T, mpsc::error::TryRecvError> {
        let (item, n) = self.rx.try_recv()?;
        self.bytes.fetch_sub(n, Ordering::Relaxed);
        Ok(item)
    }

    /// Bytes queued (the sizes given to [`Inbox::push_sized`]).
    pub fn queued_bytes(&self) -> usize {
        self.bytes.load(Ordering::Relaxed)
    }
}

/// A bounded inbox of `capacity` items named `name` in the counters.
pub fn inbox<T>(
    capacity: usize,
    name: &'static str,
    counters: Counters,
) -> (Inbox<T>, InboxReceiver<T>) {
    inbox_bytes(capacity, usize::MAX, name, counters)
}

/// A bounded inbox of `capacity` items and `max_bytes` bytes of payload.
pub fn inbox_bytes<T>(
    capacity: usize,
    max_bytes: usize,
    name: &'static str,
    counters: Counters,
) -> (Inbox<T>, InboxReceiver<T>) {
    let (tx, rx) = mpsc::channel(capacity.max(1));
    let bytes = Arc::new(AtomicUsize::new(0));
    (
        Inbox {
            tx,
            name,
            counters,
            bytes: bytes.clone(),
            max_bytes,
        },
        InboxReceiver { rx, bytes },
    )
}

impl<T> Inbox<T> {
    /// Queues `item` without blocking. Returns `false` (and counts it) if it was dropped because
    /// the queue is full or the receiver is gone.
    pub fn push(&self, item: T) -> bool {
        self.push_sized(item, 0)
    }

    /// Queues `item`, `n` bytes of payload, without blocking; `false` (counted) if it was
    /// dropped: the queue full in items or in bytes, or the receiver gone.
    pub fn push_sized(&self, item: T, n: usize) -> bool {
        let before = self.bytes.fetch_add(n, Ordering::Relaxed);
        if before.saturating_add(n) > self.max_bytes {
            self.bytes.fetch_sub(n, Ordering::Relaxed);
            self.counters
                .incr(&format!("dropped.{}.bytes_full", self.name));
            return false;
        }
        match self.tx.try_send((item, n)) {
            Ok(()) => true,
            Err(e) => {
                self.bytes.fetch_sub(n, Ordering::Relaxed);
                let why = match e {
                    mpsc::error::TrySendError::Full(_) => "queue_full",
                    mpsc::error::TrySendError::Closed(_) => "closed",
                };
                self.counters.incr(&format!("dropped.{}.{why}", self.name));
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

    #[test]
    fn bytes_are_bounded_and_given_back() {
        let counters = Counters::default();
        let (tx, mut rx) = inbox_bytes::<u32>(100, 1000, "tiles", counters.clone());
        assert!(tx.push_sized(1, 600));
        assert!(!tx.push_sized(2, 600));
        assert_eq!(counters.get("dropped.tiles.bytes_full"), 1);
        assert!(tx.push_sized(3, 400));
        assert_eq!(rx.queued_bytes(), 1000);
        assert_eq!(rx.try_recv().unwrap(), 1);
        assert_eq!(rx.queued_bytes(), 400);
        assert!(tx.push_sized(4, 600));
        assert_eq!(rx.try_recv().unwrap(), 3);
        assert_eq!(rx.try_recv().unwrap(), 4);
        assert_eq!(rx.queued_bytes(), 0);
    }
}
