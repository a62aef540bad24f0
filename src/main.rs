//! `grainlab`: the command line; with the `app` feature and no arguments, the desktop app.

use clap::Parser;

fn main() {
    #[cfg(feature = "app")]
    if std::env::args().len() == 1 {
        if let Err(e) = grainlab::app::run_native() {
            eprintln!("error: the app could not start: {e}");
            eprintln!("(it needs a display: DISPLAY or WAYLAND_DISPLAY; without one, try `grainlab --help`)");
            std::process::exit(2);
        }
        return;
    }
    let cli = grainlab::cli::Cli::parse();
    std::process::exit(grainlab::cli::main_with(cli));
}
