//! Evaluating machine-learned correctness properties: Table I of the paper on generated data
//! (`experiments`, `report`), the transfer experiment on corpora of logs from other simulators
//! (`corpus`, `transfer`, `transfer_report`) and the recorded-traffic experiment
//! (`real_traffic`). It sits above `mlcp-scan`: held-out logs are scanned as users scan them.

pub mod corpus;
pub mod error;
pub mod experiments;
pub mod real_traffic;
pub mod report;
pub mod transfer;
pub mod transfer_report;

pub use error::EvalError;
