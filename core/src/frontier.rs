//! (module under construction: see the workspace issues)
