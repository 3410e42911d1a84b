//! gearsim: spur-gear pairs with backlash, after Yang and Sun (1985).
//!
//! See `docs/MODEL.md` for the model as implemented; [`model`] implements it.

pub mod bench;
pub mod cli;
pub mod config;
pub mod ensemble;
pub mod gpu;
pub mod integrate;
pub mod metrics;
pub mod model;
pub mod output;
pub mod plot;
pub mod rng;
pub mod simulate;
