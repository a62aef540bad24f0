#!/usr/bin/env bash
# Builds the browser app into web/dist/ (index.html, grainlab.js, grainlab_bg.wasm): a static site
# that works from any file server, offline. Needs wasm-bindgen-cli at the version in Cargo.lock and
# wasm-opt 132 (npm `binaryen`, pinned in web/package-lock.json; Debian's binaryen 108 breaks the
# wasm); both are installed here if missing. Serve: python3 -m http.server -d web/dist 8080
# WASM_OPT=0 skips wasm-opt (it takes about 2 minutes on 2 cores). Its output is kept in
# target/wasm-opt/, named by the SHA-256 of its input, and reused while the input is unchanged.
set -euo pipefail
cd "$(dirname "$0")/.."
rustup target list --installed | grep -qx wasm32-unknown-unknown || rustup target add wasm32-unknown-unknown
wb_version=$(grep -A1 '^name = "wasm-bindgen"$' Cargo.lock | sed -n 's/^version = "\(.*\)"$/\1/p')
wasm-bindgen --version 2>/dev/null | grep -qF "$wb_version" || cargo install wasm-bindgen-cli --version "$wb_version"
RUSTFLAGS="${RUSTFLAGS:-} -C target-feature=+simd128" \
  cargo rustc --profile web --lib --target wasm32-unknown-unknown --no-default-features --features app --crate-type cdylib
rm -rf web/dist && mkdir -p web/dist
wasm-bindgen --target web --no-typescript --out-dir web/dist target/wasm32-unknown-unknown/web/grainlab.wasm
wasm=web/dist/grainlab_bg.wasm
if [ "${WASM_OPT:-1}" != 0 ]; then
  [ -x web/node_modules/.bin/wasm-opt ] || npm ci --prefix web --no-audit --no-fund
  raw=$(stat -c %s "$wasm")
  cache=target/wasm-opt
  key=$( (sha256sum "$wasm"; web/node_modules/.bin/wasm-opt --version) | sha256sum | cut -c1-32)
  if [ -f "$cache/$key.wasm" ]; then
    cp "$cache/$key.wasm" "$wasm"
    echo "wasm-opt -O2: its input is unchanged, output reused ($cache/$key.wasm)"
  else
    # The features rustc's wasm32 target and +simd128 emit; -O2 optimises for speed.
    web/node_modules/.bin/wasm-opt -O2 --enable-simd --enable-bulk-memory --enable-nontrapping-float-to-int \
      --enable-sign-ext --enable-mutable-globals --enable-reference-types --enable-multivalue \
      "$wasm" -o "$wasm.opt"
    mv "$wasm.opt" "$wasm"
    rm -rf "$cache" && mkdir -p "$cache" && cp "$wasm" "$cache/$key.wasm"
    echo "wasm-opt -O2: $raw -> $(stat -c %s "$wasm") bytes"
  fi
fi
cp web/index.html web/worker.js web/dist/
echo "web/dist: $(stat -c %s "$wasm") bytes of wasm ($(gzip -9 -c "$wasm" | wc -c) gzipped), $(stat -c %s web/dist/grainlab.js) bytes of JS"
