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

step "the app's live controls (feature app, no window needed)"
cargo test --release --features app --test app

step "core for wasm32-unknown-unknown"
cargo build --target wasm32-unknown-unknown --no-default-features

step "the core's browser suite (wasm32 in headless Chromium, via wasm-bindgen-test-runner)"
# Debian's Chromium and its driver (the browser suites); ImageMagick's /usr/bin/convert (e2e check).
if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null || [ ! -x /usr/bin/convert ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver imagemagick
fi
# wasm-bindgen-cli must be the version of wasm-bindgen in Cargo.lock (no --locked: see toolchain notes).
wb_version=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
if ! wasm-bindgen --version 2>/dev/null | grep -qF "$wb_version"; then
  cargo install wasm-bindgen-cli --version "$wb_version"
fi
CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUNNER=wasm-bindgen-test-runner CHROMEDRIVER="$(command -v chromedriver)" \
  WASM_BINDGEN_TEST_ONLY_WEB=1 cargo test --release --target wasm32-unknown-unknown --no-default-features --test web

step "browser end-to-end: build web/dist, load it in headless Chromium, screenshot, check grains and plot"
./web/build.sh > /dev/null
[ -d web/node_modules/playwright-core ] || npm ci --prefix web --no-audit --no-fund
node web/e2e.mjs 20

step "bench and tradeoff (they must run; timings are reported, never asserted)"
cargo run --release --quiet -- bench --packing tests/data/packing-500.txt --steps 200 --threads 2
cargo run --release --quiet -- tradeoff --quick --out target/tradeoff-quick > /dev/null

step "validation cases (grainlab validate)"
cargo run --release --quiet -- validate
