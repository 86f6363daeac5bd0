//! `chutesim campaign`.
pub mod dispersion;
