#!/usr/bin/env bash
# Builds the browser app into web/dist/ (index.html, grainlab.js, grainlab_bg.wasm): a static site
# that works from any file server, offline. Needs wasm-bindgen-cli at the version in Cargo.lock
# (installed here if missing). Serve: python3 -m http.server -d web/dist 8080
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
wb_version=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
wasm-bindgen --version 2>/dev/null | grep -qF "$wb_version" || cargo install wasm-bindgen-cli --version "$wb_version"
RUSTFLAGS="${RUSTFLAGS:-} -C target-feature=+simd128" \
  cargo build --release --lib --target wasm32-unknown-unknown --no-default-features --features app
rm -rf web/dist && mkdir -p web/dist
wasm-bindgen --target web --no-typescript --out-dir web/dist target/wasm32-unknown-unknown/release/grainlab.wasm
cp web/index.html web/dist/
ls -l web/dist
