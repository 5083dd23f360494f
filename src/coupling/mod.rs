//! (to be written)

pub mod drag;
