//! Stage timers of `World::step`. Natively they read a monotonic clock; on WebAssembly (where
//! `std::time::Instant` panics) they are off and read zero — the app times whole frames instead.

/// Accumulated wall time of each stage of the step (s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    /// Neighbour-list rebuilds (cell grid, candidate pairs, history merge).
    pub neighbours: f64,
    /// Grain–grain contact forces.
    pub contacts: f64,
    /// Grain–wall contact forces.
    pub walls: f64,
    /// Grain–body contact forces (intruders).
    pub bodies: f64,
    /// Velocity-Verlet kicks and drift, wall motion, guards.
    pub integration: f64,
    /// Analysis done inside the step loop (stress, energy); accumulated by callers.
    pub analysis: f64,
}

impl StageTimes {
    /// Sum of all stages (s).
    pub fn total(&self) -> f64 {
        self.neighbours + self.contacts + self.walls + self.bodies + self.integration + self.analysis
    }
}

/// A stopwatch that costs nothing when disabled.
#[derive(Clone, Copy)]
pub(crate) struct Stopwatch {
    #[cfg(not(target_arch = "wasm32"))]
    start: Option<std::time::Instant>,
}

impl Stopwatch {
    #[inline]
    pub(crate) fn start(enabled: bool) -> Stopwatch {
        #[cfg(not(target_arch = "wasm32"))]
        {
            Stopwatch { start: if enabled { Some(std::time::Instant::now()) } else { None } }
        }
        #[cfg(target_arch = "wasm32")]
        {
            let _ = enabled;
            Stopwatch {}
        }
    }

    /// Seconds since `start`, and restarts.
    #[inline]
    pub(crate) fn lap(&mut self) -> f64 {
        #[cfg(not(target_arch = "wasm32"))]
        {
            match self.start {
                Some(s) => {
                    let now = std::time::Instant::now();
                    self.start = Some(now);
                    (now - s).as_secs_f64()
                }
                None => 0.0,
            }
        }
        #[cfg(target_arch = "wasm32")]
        {
            0.0
        }
    }
}
