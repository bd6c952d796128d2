//! zenoh plumbing shared by Cairn's binaries.
//!
//! Each binary still has exactly one transport module that talks to zenoh; this crate holds what
//! those modules have in common: session settings that cannot scout the network
//! ([`settings`]), bounded inboxes that hand samples from zenoh's callbacks to the decision loop
//! without ever blocking zenoh ([`inbox`]), counters for what was dropped or rejected
//! ([`metrics`]), config-file loading ([`config`]), a typed, validating publish/subscribe view of a session ([`link`]), and the
//! conversions between wire messages and `cairn-core` types ([`wire`]), and the fault layer that applies
//! a fault plan to received radio traffic ([`faults`]).
//!
//! Everything but [`wire`], [`metrics`] and [`config`] needs zenoh and tokio and is behind the default `zenoh` feature;
//! without it (`default-features = false`) the crate is the wire conversions, counters and config-file reading alone, which the
//! fuzz targets (`fuzz/`) use so that they test the code the agents run without building zenoh.

pub mod config;
#[cfg(feature = "zenoh")]
mod daemon;
#[cfg(feature = "zenoh")]
pub mod faults;
#[cfg(feature = "zenoh")]
pub mod identity;
#[cfg(feature = "zenoh")]
pub mod inbox;
#[cfg(feature = "zenoh")]
pub mod link;
pub mod metrics;
pub mod replay;
pub mod ros;
#[cfg(feature = "zenoh")]
pub mod rosnode;
#[cfg(feature = "zenoh")]
pub mod settings;
pub mod wire;

#[cfg(feature = "zenoh")]
pub use daemon::{
    AttachError, CLEAN_SHUTDOWN, METRICS_PERIOD, OpenError, RunFlags, RunOptions, exit_code,
    incarnation, init_logging, open, shutdown_signal, unix_now,
};
#[cfg(feature = "zenoh")]
pub use faults::FaultLayer;
#[cfg(feature = "zenoh")]
pub use inbox::{Inbox, InboxReceiver, inbox, inbox_bytes};
#[cfg(feature = "zenoh")]
pub use link::{DECLARATIONS_ENV, DECLARED_PREFIX, Declared, Link, LinkError, Presence, Received};
pub use metrics::Counters;
#[cfg(feature = "zenoh")]
pub use settings::{Mode, SettingsError, ZenohSettings};
