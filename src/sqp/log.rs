//! Observers of the SQP iterations: the command line's iteration log is one of them.

use super::SqpStatus;
use serde::{Deserialize, Serialize};

/// One line of the iteration log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationLog {
    pub iter: usize,
    /// Objective in the problem's units.
    pub objective: f64,
    /// Scaled primal infeasibility.
    pub primal: f64,
    /// Scaled dual infeasibility (stationarity).
    pub dual: f64,
    pub complementarity: f64,
    /// Step length of the line search that led to this iterate.
    pub step: f64,
    /// ℓ1 penalty parameter.
    pub penalty: f64,
    /// Largest entry of the scaled step that led to this iterate.
    pub step_norm: f64,
    /// Whether the last subproblem used the exact Hessian (else element-wise clamping).
    pub exact_hessian: bool,
    /// Half-width of the step box for the next step.
    pub trust_box: f64,
    /// Interior-point iterations of the last QP.
    pub qp_iterations: usize,
    /// Wall time since the start of the solve.
    pub seconds: f64,
    /// The work of the iteration that led to this iterate (all zero for the first line:
    /// the start's), which says why an iteration was expensive: the trial points the line
    /// search evaluated, ...
    #[serde(default)]
    pub line_search_trials: usize,
    /// ... the subproblems Clarabel solved (retries, steering, corrections included), ...
    #[serde(default)]
    pub qp_solves: usize,
    /// ... their interior-point iterations, ...
    #[serde(default)]
    pub iteration_qp_iterations: usize,
    /// ... and its wall time.
    #[serde(default)]
    pub iteration_seconds: f64,
    /// The iteration took more than [`EXPENSIVE`] times the median of the ones before it
    /// (and at least [`EXPENSIVE_FLOOR`]).
    #[serde(default)]
    pub expensive: bool,
}

/// An iteration taking this many times the median iteration counts as expensive, ...
pub const EXPENSIVE: f64 = 5.0;
/// ... if it takes this long at least (seconds): shorter ones are at the scale of the
/// scheduler's noise.
pub const EXPENSIVE_FLOOR: f64 = 0.05;

impl IterationLog {
    /// Why the iteration was expensive, as the log prints it; `None` if it was not.
    pub fn expense(&self) -> Option<String> {
        self.expensive.then(|| {
            format!(
                "iteration {} took {:.3} s: {} line-search trial{}, {} Clarabel solve{} ({} interior-point iterations)",
                self.iter,
                self.iteration_seconds,
                self.line_search_trials,
                if self.line_search_trials == 1 { "" } else { "s" },
                self.qp_solves,
                if self.qp_solves == 1 { "" } else { "s" },
                self.iteration_qp_iterations
            )
        })
    }
}

/// Receives the progress of a solve; every method does nothing by default.
pub trait Observer {
    /// After each iteration (and for the initial point, iteration 0).
    fn iteration(&mut self, _log: &IterationLog) {}
    /// Something was wrong with the input but could be fixed (e.g. a guess clipped).
    fn warn(&mut self, _message: &str) {}
    /// What the solve does next (e.g. the start of a mesh of a sequence).
    fn note(&mut self, _message: &str) {}
    /// The solve ended with `status`; `message` says why when it is not a success.
    fn finish(&mut self, _status: SqpStatus, _message: &str) {}
}

/// Discards everything.
pub struct Silent;
impl Observer for Silent {}
