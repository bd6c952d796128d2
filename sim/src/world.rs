//! Simulated world (under construction).
