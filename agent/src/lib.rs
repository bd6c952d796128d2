//! Cairn robot agent (under construction).

pub mod logic;
