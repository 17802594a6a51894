//! Simulator crate (see issue: simulator).
pub fn placeholder() {}
