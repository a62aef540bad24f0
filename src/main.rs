//! `grainlab`: the command line (and, with the `app` feature, the desktop app when run without
//! arguments).

use clap::Parser;

fn main() {
    let cli = grainlab::cli::Cli::parse();
    std::process::exit(grainlab::cli::main_with(cli));
}
