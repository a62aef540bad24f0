#!/usr/bin/env bash
# Runs every test of grainlab. Installs what it needs and is missing (skipping what is there):
# the rustup wasm32 target now; Debian packages and pinned cargo tools as the app and browser
# suites land. Idempotent; safe on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "toolchain"
if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
  rustup target add wasm32-unknown-unknown
fi

step "native tests (release: the physics cases need optimised code)"
cargo test --release --all-targets

step "core for wasm32-unknown-unknown"
cargo build --target wasm32-unknown-unknown --no-default-features

step "bench and tradeoff (they must run; timings are reported, never asserted)"
cargo run --release --quiet -- bench --packing tests/data/packing-500.txt --steps 200 --threads 2
cargo run --release --quiet -- tradeoff --quick --out target/tradeoff-quick > /dev/null

step "validation cases (grainlab validate)"
cargo run --release --quiet -- validate
