//! Cairn coordinator: collects bids, assigns targets exactly, broadcasts assignments.

pub mod logic;
pub mod solve;
