//! Where a trial's wall time goes: physics steps and their wall time per phase (settle,
//! approach, close, hold). Per trial state, never part of a result (wall time is not
//! deterministic); `graspmap bench` prints it.

use std::time::Instant;

/// A phase of a trial.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Settling in the preshape at the start pose.
    Settle = 0,
    /// Approaches, retreats and replans until closing starts.
    Approach = 1,
    /// Closing the synergy until stall.
    Close = 2,
    /// The hold test: lift and dwell.
    Hold = 3,
}

impl Phase {
    /// Every phase, in trial order.
    pub const ALL: [Phase; 4] = [Phase::Settle, Phase::Approach, Phase::Close, Phase::Hold];
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        ["settle", "approach", "close", "hold"][self as usize]
    }
}

/// Steps and wall seconds spent in each phase.
#[derive(Clone, Debug, Default)]
pub struct PhaseClock {
    current: usize,
    /// Physics steps per phase (index = `Phase as usize`).
    pub steps: [u64; 4],
    /// Steps fast-forwarded kinematically per phase (free space, no contact possible).
    pub skipped: [u64; 4],
    /// Wall seconds per phase (stepping and the per-step sensing readout).
    pub wall_s: [f64; 4],
    since: Option<Instant>,
}

impl PhaseClock {
    /// Starts timing `phase` (closes the running one).
    pub fn enter(&mut self, phase: Phase) {
        self.stop();
        self.current = phase as usize;
        self.since = Some(Instant::now());
    }
    /// Stops the running phase's clock.
    pub fn stop(&mut self) {
        if let Some(t) = self.since.take() {
            self.wall_s[self.current] += t.elapsed().as_secs_f64();
        }
    }
    /// Counts one physics step in the current phase.
    pub fn count_step(&mut self) {
        self.steps[self.current] += 1;
    }
    /// Counts `n` fast-forwarded steps in the current phase.
    pub fn count_skipped(&mut self, n: u64) {
        self.skipped[self.current] += n;
    }
    /// Adds another trial's figures (for totals over several trials).
    pub fn add(&mut self, o: &PhaseClock) {
        for i in 0..4 {
            self.steps[i] += o.steps[i];
            self.skipped[i] += o.skipped[i];
            self.wall_s[i] += o.wall_s[i];
        }
    }
}
