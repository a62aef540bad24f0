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
    // Rust ignores SIGPIPE, so printing to a closed pipe panics; the default action ends the
    // process quietly instead, as for any Unix tool whose reader has gone.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = grainlab::cli::Cli::parse();
    std::process::exit(grainlab::cli::main_with(cli));
}
