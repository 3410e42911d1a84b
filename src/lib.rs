//! gearsim: spur-gear pairs with backlash, after Yang and Sun (1985).
//!
//! See `../shared/MODEL.md` for the model; [`model`] implements it.

pub mod integrate;
pub mod metrics;
pub mod model;
