//! Simulated network (under construction).
