//! The integration tests, one test binary (so the crate's dependencies are linked once, not
//! once per file). Each module runs the real `mlcp-audit` binary, or the library's public API,
//! on real files; select one file's tests with `cargo test --test it FILE::`.

mod common;
mod report_common;
mod s3_common;
mod scan_common;

mod architecture;
mod commonroad_cli;
mod commonroad_crime;
mod eval_cli;
mod generate_cli;
mod generate_estimate;
mod ingest_props;
mod ingest_tables;
mod mcap_cli;
mod mcap_conformance;
mod mcap_errors;
mod mcap_proptest;
mod mcap_roundtrip;
mod model_cli;
mod model_recipe;
mod query_cli;
mod ray_deploy;
mod recorded_traffic;
mod report_cli;
mod report_html;
mod road_frame;
mod rosbag2_bags;
mod samples_cli;
mod scan_cli;
mod scan_families;
mod scan_model;
mod scan_noise;
mod scan_realism;
mod scan_samples;
mod scan_scenarios;
mod sim_rollout;
mod sim_scenarios;
mod sql_cli;
mod storage_s3;
mod sumo_corpus;
mod train_cli;
mod validation_checksums;
