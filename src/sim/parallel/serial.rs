//! The thread team's stand-in for builds without the `parallel` feature (and for wasm32): one
//! part, run on the calling thread. A world of one thread never starts a team; asking for more
//! is refused here, with the reason.

/// A team of one part.
pub(crate) struct Team;

impl Team {
    /// Only `threads` = 1 runs in this build.
    pub(crate) fn new(threads: usize) -> std::io::Result<Team> {
        if threads == 1 {
            return Ok(Team);
        }
        Err(std::io::Error::new(
            std::io::ErrorKind::Unsupported,
            "this build has no `parallel` feature (or targets wasm32): valid range is threads = 1",
        ))
    }

    /// Number of parts of every job: one.
    pub(crate) fn parts(&self) -> usize {
        1
    }

    /// Runs part 0.
    pub(crate) fn run(&self, f: &(dyn Fn(usize) + Sync)) {
        f(0)
    }

    /// Whether a waiting thread yields its core (no other thread to wait for).
    pub(crate) fn yields(&self) -> bool {
        false
    }
}

/// Waits until `ready()`; with one part it already is.
pub(crate) fn wait_until(_yields: bool, mut ready: impl FnMut() -> bool) {
    while !ready() {
        std::hint::spin_loop();
    }
}
