#!/usr/bin/env bash
# Regenerates the committed figures of the README (reference studies) into docs/study/.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
./target/release/demeter study accuracy hertz-impact --out docs/study/hertz-impact
./target/release/demeter study accuracy two-discs --out docs/study/two-discs
./target/release/demeter study stability --out docs/study/stability
./target/release/demeter study order | tee docs/study/order.txt
