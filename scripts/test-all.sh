#!/usr/bin/env bash
# Runs every check and test of the project, as CI does (.ci/run calls this script).
# Needs only Rust (rustup toolchain with rustfmt and clippy); installs what the tests need itself.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

rustup component add rustfmt clippy >/dev/null 2>&1 || true

step "Open MPI and libclang for the MPI build (Debian packages, feature demeter/mpi)"
# rsmpi binds the system's MPI with bindgen: libopenmpi-dev (and mpirun from openmpi-bin for the
# 2-rank tests), libclang-dev; installed with apt-get when missing
if ! command -v mpirun >/dev/null || ! dpkg -s libopenmpi-dev libclang-dev >/dev/null 2>&1; then
  sudo_cmd=""
  if [ "$(id -u)" != 0 ]; then sudo_cmd="sudo"; fi
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq libopenmpi-dev openmpi-bin libclang-dev >/dev/null
fi
# one feature set for clippy, doc and the tests: one shared build
features="--features demeter/mpi"

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (warnings are errors)"
cargo clippy --workspace --all-targets --locked $features -- -D warnings

step "demeter-fmu builds the engine without the CLI's dependencies"
# the FMU is loaded by other tools: it must not compile clap, indicatif or plotters (feature `cli`)
fmu_tree=$(cargo tree -p demeter-fmu -e normal --locked)
if grep -E '\b(clap|indicatif|plotters)\b' <<<"$fmu_tree"; then
  echo "demeter-fmu depends on a CLI crate (above): depend on demeter with default-features = false" >&2
  exit 1
fi

step "cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked $features

step "Python environment for the FMU and topic-level tests (PyPI packages, in target/pyvenv)"
# fmpy imports the FMUs; cyclonedds and iceoryx2 are the ROS 2 / shared-memory peers;
# mcap-ros2-support and rosbags read the recordings back
if [ ! -x target/pyvenv/bin/python ] || ! target/pyvenv/bin/python -c "import fmpy, cyclonedds, iceoryx2, mcap_ros2, rosbags" 2>/dev/null; then
  python3 -m venv target/pyvenv
  target/pyvenv/bin/pip install --quiet --disable-pip-version-check \
    "fmpy==0.3.32" "cyclonedds==11.0.1" "iceoryx2==0.10.0" "mcap-ros2-support==0.6.0" "rosbags==0.11.9"
fi
export DEMETER_PYTHON="$PWD/target/pyvenv/bin/python"

step "ROS 2 Python stack for the rclpy tests (pinned ros-* wheels, demeter_msgs and tf2_msgs built with cmake, in target/ros2venv)"
# installs Debian's cmake and g++ when missing; skipped while its inputs are unchanged
scripts/ros2-env.sh >/dev/null
export DEMETER_ROS2_PYTHON="$PWD/target/ros2venv/bin/python"

step "FMU library and packager (the fmpy tests load the cdylib, which cargo test does not build)"
cargo build --locked -p demeter-fmu

step "cargo test (optimised test profile, one build shared by all test binaries)"
cargo test --workspace --locked $features -- --test-threads=2

step "all checks passed"
