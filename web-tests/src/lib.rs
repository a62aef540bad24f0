//! Nothing here: the browser suite is `tests/web.rs`, run by
//! `wasm-pack test --headless --chrome --release web-tests` (see scripts/test.sh). A crate of its
//! own so that the suite builds the core alone, without the CLI and app that grainlab's default
//! features bring.
