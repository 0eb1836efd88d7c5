#!/usr/bin/env bash
# Runs every check and test of the project, as CI does (.ci/run calls this script).
# Needs only Rust (rustup toolchain with rustfmt and clippy); installs what the tests need itself.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

rustup component add rustfmt clippy >/dev/null 2>&1 || true

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (warnings are errors)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked

step "cargo test (optimised test profile, one build shared by all test binaries)"
cargo test --workspace --locked -- --test-threads=2

step "all checks passed"
