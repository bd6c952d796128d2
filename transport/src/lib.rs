//! zenoh plumbing shared by Cairn's binaries.
//!
//! Each binary still has exactly one transport module that talks to zenoh; this crate holds what
//! those modules have in common: session settings that cannot scout the network
//! ([`settings`]), bounded inboxes that hand samples from zenoh's callbacks to the decision loop
//! without ever blocking zenoh ([`inbox`]), and counters for what was dropped or rejected
//! ([`metrics`]).

pub mod inbox;
pub mod metrics;
pub mod settings;

pub use inbox::{Inbox, inbox};
pub use metrics::Counters;
pub use settings::{Mode, SettingsError, ZenohSettings};

/// Opens a zenoh session from validated settings.
pub async fn open(settings: &ZenohSettings) -> Result<zenoh::Session, OpenError> {
    let config = settings.to_config()?;
    zenoh::open(config)
        .await
        .map_err(|e| OpenError::Zenoh(e.to_string()))
}

/// Why a session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The settings are invalid.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// zenoh failed to open the session (router unreachable, bad credentials, port in use, …).
    #[error("could not open the zenoh session: {0}")]
    Zenoh(String),
}
