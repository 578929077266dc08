//! Offline replay of recorded pose bags through the node's own pipeline.

pub mod plot;
// pub mod run; (needs crate::bag)
pub mod summary;

pub use summary::{PairSummary, ReplaySummary};
