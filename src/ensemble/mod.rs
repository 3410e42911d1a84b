//! Monte-Carlo studies: sampling members from distributions and tolerances.

pub mod sampling;
