//! Cairn wire contract (under construction).
