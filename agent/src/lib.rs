//! Cairn robot agent (under construction).
