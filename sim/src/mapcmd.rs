//! `cairn-sim map …` commands (under construction).
