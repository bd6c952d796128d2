//! Helpers for Cairn multi-process tests.
