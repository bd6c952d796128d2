//! `cairn-coordinator solve`: times the assignment solver on LAPMAT1 matrices (under construction).
