//! The frame clock: the frame rate and the simulation's share of each frame.

use web_time::Instant;

/// Frame rate and the simulation's share of each frame. The step budget shrinks when drawing is
/// slow so that the UI keeps `TARGET_FPS`; it never exceeds `MAX_BUDGET_MS` (which leaves a
/// 60 Hz frame room to draw). When drawing alone is too slow for `TARGET_FPS` (software
/// rendering), the frame rate is lost already, and the simulation gets the drawing's time beyond
/// a `TARGET_FPS` frame (up to `SLOW_BUDGET_MS`): nearly an equal share when drawing is much
/// slower, so the frame rate drops by at most half below what drawing allows, and the run reaches
/// what it is there to show (a settled silo, a drag curve) in a fraction of the time a smaller
/// share would take.
#[derive(Clone, Copy, Debug)]
pub struct FrameClock {
    last: Option<Instant>,
    /// Frames per second (moving average).
    pub fps: f64,
    /// Milliseconds per frame spent outside the simulation (moving average).
    pub other_ms: f64,
    /// Milliseconds of simulation allowed in the next frame.
    pub budget_ms: f64,
    /// Frames drawn.
    pub frames: u64,
}

/// Frame rate the step budget protects (frames/s).
pub const TARGET_FPS: f64 = 40.0;

/// Largest step budget when drawing is fast (ms per frame).
pub const MAX_BUDGET_MS: f64 = 14.0;

/// Largest step budget when drawing alone is slower than `TARGET_FPS` (ms per frame).
pub const SLOW_BUDGET_MS: f64 = 500.0;

impl FrameClock {
    pub(crate) fn new() -> FrameClock {
        FrameClock { last: None, fps: 0.0, other_ms: 0.0, budget_ms: MAX_BUDGET_MS, frames: 0 }
    }

    /// Call once per frame with the milliseconds the simulation took in the previous frame.
    pub(crate) fn tick(&mut self, sim_ms: f64) {
        let now = Instant::now();
        if let Some(last) = self.last {
            let frame_ms = (now - last).as_secs_f64() * 1e3;
            let a = if self.frames < 3 { 1.0 } else { 0.1 };
            self.fps = (1.0 - a) * self.fps + a * 1e3 / frame_ms.max(1e-3);
            self.other_ms = (1.0 - a) * self.other_ms + a * (frame_ms - sim_ms).max(0.0);
            let fast = (1e3 / TARGET_FPS - self.other_ms).min(MAX_BUDGET_MS);
            let slow = self.other_ms - 1e3 / TARGET_FPS;
            self.budget_ms = fast.max(slow).clamp(1.0, SLOW_BUDGET_MS);
        }
        self.frames += 1;
        self.last = Some(now);
    }
}
