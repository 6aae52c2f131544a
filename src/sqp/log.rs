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
