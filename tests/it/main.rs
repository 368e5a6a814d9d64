//! The CLI's integration tests, one test binary (so the dependencies are linked once, not once
//! per file). Each module runs the real `mlcp-audit` binary on real files, or checks what the
//! binary's users rely on (the workspace's rules, the corpora's checksums); a library's own
//! integration tests are in its crate's `tests/`. Select one file's tests with
//! `cargo test --features lstm -p mlcp-audit --test it FILE::`.

mod common;
mod emulator_common;
mod report_common;
mod s3_common;
mod scan_common;

mod annotate_cli;
mod architecture;
mod commonroad_cli;
mod convert_cli;
mod deploy_files;
mod eval_cli;
mod generate_cli;
mod generate_estimate;
mod ingest_props;
mod ingest_tables;
mod mcap_cli;
mod mcap_conformance;
mod mcap_proptest;
mod model_cli;
mod query_cli;
mod ray_deploy;
mod recorded_traffic;
mod report_cli;
mod report_html;
mod rosbag2_bags;
mod samples_cli;
mod scan_cli;
mod scan_families;
mod scan_model;
mod scan_realism;
mod scan_samples;
mod shell_cli;
mod sql_cli;
mod storage_azure;
mod storage_gcs;
mod storage_http;
mod storage_s3;
mod sumo_corpus;
mod train_cli;
mod validation_checksums;
