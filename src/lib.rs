//! mlcp-audit: offline forensic analysis of autonomous-vehicle telemetry with machine-learned
//! correctness properties (MLCPs).
//!
//! Data flows one way:
//!
//! ```text
//!  logs (MCAP, highD, CSV/Parquet)      simulator (sim) + HybridPair CE (ce)
//!              │ ingest                            │ generate
//!              ▼                                   ▼
//!        ┌──────────────── TrajectoryFrame (frame) ────────────────┐
//!        │  one row per actor per sample, SI units, world frame    │
//!        └─────────────────────────────────────────────────────────┘
//!              │ features (one code path for training and scanning)
//!              ▼
//!          mlcp (train / eval / score)  ──►  scan (events, collisions) ──► fault ──► report
//! ```
//!
//! Every module speaks [`frame::TrajectoryFrame`]; no module reaches back up the chain.

pub mod ce;
pub mod cli;
pub mod commands;
pub mod condition;
pub mod error;
pub mod fault;
pub mod features;
pub mod frame;
pub mod geom;
pub mod ingest;
pub mod mlcp;
pub mod plot;
pub mod query;
pub mod report;
pub mod road;
pub mod scan;
pub mod sim;
pub mod sql;
pub mod storage;
