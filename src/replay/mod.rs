//! Offline replay of recorded pose bags through the node's own pipeline.

pub mod plot;
pub mod run;
pub mod summary;

pub use summary::{DroppedInputs, PairSummary, ReplaySummary};
