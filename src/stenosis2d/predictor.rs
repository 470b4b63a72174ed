//! The starting point of each time step's Newton iteration in a periodic run
//! ([`super::Simulation::run_periodic`]): of the linear extrapolation 2x(t) − x(t − dt), the
//! quadratic one 3x(t) − 3x(t − dt) + x(t − 2dt) and the state one period before, the one that
//! was closest to the converged velocities on the step before. Near the periodic state the
//! period guess is within the Newton tolerance (one iteration per step); over the smooth parts
//! of a cycle the quadratic one halves what the linear one leaves to Newton; at a sharp change
//! of the waveform the linear one is the safer. Measuring the three costs three vector passes
//! per step, against an assembly and a triangular solve per Newton iteration saved; the period
//! guess keeps one state per step of the cycle (100 steps at 42 500 dofs: 34 MB).

use super::model::LesionState;

/// Which guess the next step starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Choice {
    /// The linear extrapolation (the state itself on the first step, the solver's own guess).
    Linear,
    Quadratic,
    Period,
}

/// Guesses of a periodic run and the record of how good each was.
#[derive(Debug)]
pub struct Predictor {
    on: bool,
    /// Velocity unknowns (the leading part of the state; the measure of closeness).
    nvel: usize,
    /// The states of the cycle before, by step of the cycle; each is overwritten by the
    /// current cycle's once it has been used.
    period: Vec<Vec<f64>>,
    /// x(t − 2dt) before a step, and whether it belongs to this run.
    older: Vec<f64>,
    older_valid: bool,
    linear: Vec<f64>,
    quadratic: Vec<f64>,
    /// Which guesses the current step has.
    have_linear: bool,
    have_quadratic: bool,
    have_period: bool,
    choice: Choice,
    /// Steps started from each guess (linear, quadratic, period).
    pub used: [u64; 3],
}

impl Predictor {
    /// A predictor for states of `dofs` unknowns, the first `nvel` velocities; `on = false`:
    /// every step starts from the solver's linear extrapolation.
    pub(super) fn new(on: bool, dofs: usize, nvel: usize) -> Predictor {
        let buf = || if on { vec![0.0; dofs] } else { Vec::new() };
        Predictor {
            on,
            nvel,
            period: Vec::new(),
            older: buf(),
            older_valid: false,
            linear: buf(),
            quadratic: buf(),
            have_linear: false,
            have_quadratic: false,
            have_period: false,
            choice: Choice::Linear,
            used: [0; 3],
        }
    }

    /// The guess for the step `slot` (0-based) of cycle `cycle` (0-based) from `state`, the
    /// state before it; None on the first step (the solver starts from the state).
    pub(super) fn guess(&mut self, state: &LesionState, cycle: u32, slot: usize) -> Option<&[f64]> {
        if !self.on {
            return None;
        }
        self.have_period = cycle > 0 && slot < self.period.len();
        self.have_linear = state.steps >= 1;
        self.have_quadratic = state.steps >= 2 && self.older_valid;
        if state.steps >= 1 {
            for i in 0..state.x.len() {
                let (a, b) = (state.x[i], state.x_prev[i]);
                self.linear[i] = 2.0 * a - b;
                if self.have_quadratic {
                    self.quadratic[i] = 3.0 * (a - b) + self.older[i];
                }
            }
            self.older.copy_from_slice(&state.x_prev);
            self.older_valid = true;
        } else {
            self.older_valid = false;
        }
        let choice = match self.choice {
            Choice::Quadratic if self.have_quadratic => Choice::Quadratic,
            Choice::Period if self.have_period => Choice::Period,
            _ => Choice::Linear,
        };
        self.used[choice as usize] += 1;
        match choice {
            // computed above for the measure: the solver need not compute it again
            Choice::Linear if self.have_linear => Some(&self.linear),
            Choice::Linear => None,
            Choice::Quadratic => Some(&self.quadratic),
            Choice::Period => Some(&self.period[slot]),
        }
    }

    /// After the step `slot`: measures the guesses it had against `x`, its converged state,
    /// chooses the closest for the next step and keeps `x` for the next cycle's step `slot`.
    pub(super) fn record(&mut self, x: &[f64], slot: usize) {
        if !self.on {
            return;
        }
        let n = self.nvel;
        let dist = |g: &[f64]| {
            g[..n]
                .iter()
                .zip(&x[..n])
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        };
        let mut best = (f64::INFINITY, Choice::Linear);
        if self.have_linear {
            best = (dist(&self.linear), Choice::Linear);
        }
        if self.have_quadratic {
            let d = dist(&self.quadratic);
            if d < best.0 {
                best = (d, Choice::Quadratic);
            }
        }
        if self.have_period {
            let d = dist(&self.period[slot]);
            if d < best.0 {
                best = (d, Choice::Period);
            }
        }
        self.choice = best.1;
        match self.period.get_mut(slot) {
            Some(v) => v.copy_from_slice(x),
            None => self.period.push(x.to_vec()),
        }
    }
}
