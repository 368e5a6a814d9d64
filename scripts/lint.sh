#!/bin/sh
# The lints every commit must pass: rustfmt, and clippy with warnings denied on every crate of
# the workspace, with the `lstm` feature on every target and without it on the libraries and
# tests (the code behind `cfg(not(feature = "lstm"))`). `.ci/run` checks the formatting only: clippy's check
# build of every dependency (≈ 8 min on 2 cores) does not fit CI's 30 minutes beside the tests.
set -eu
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --features lstm -- -D warnings
cargo clippy --workspace --lib --tests -- -D warnings
