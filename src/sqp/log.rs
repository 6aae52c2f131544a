//! Observers of the SQP iterations; the IPOPT-like iteration log is one of them.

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

/// Receives the progress of a solve.
pub trait Observer {
    fn iteration(&mut self, _log: &IterationLog) {}
    fn warn(&mut self, _message: &str) {}
    fn finish(&mut self, _status: SqpStatus, _message: &str) {}
}

/// Prints the log to standard error (or nothing when `quiet`).
pub struct PrintLog {
    pub quiet: bool,
}

impl Observer for PrintLog {
    fn iteration(&mut self, l: &IterationLog) {
        if self.quiet {
            return;
        }
        if l.iter.is_multiple_of(20) {
            eprintln!(
                "{:>5} {:>15} {:>9} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8} {:>5} {:>3} {:>3} {:>5} {:>8}",
                "iter",
                "objective",
                "inf_pr",
                "inf_du",
                "compl",
                "||d||",
                "alpha",
                "box",
                "rho",
                "qp_it",
                "ls",
                "nqp",
                "ip_it",
                "time_s"
            );
        }
        eprintln!(
            "{:>4}{} {:>15.8e} {:>9.2e} {:>9.2e} {:>9.2e} {:>8.2e} {:>8.2e} {:>8.1e} {:>8.1e} {:>5} {:>3} {:>3} {:>5} {:>8.3}",
            l.iter,
            if l.exact_hessian || l.iter == 0 {
                ' '
            } else {
                'c'
            },
            l.objective,
            l.primal,
            l.dual,
            l.complementarity,
            l.step_norm,
            l.step,
            l.trust_box,
            l.penalty,
            l.qp_iterations,
            l.line_search_trials,
            l.qp_solves,
            l.iteration_qp_iterations,
            l.seconds
        );
        if let Some(why) = l.expense() {
            eprintln!("     ^ expensive: {why}");
        }
    }
    fn warn(&mut self, message: &str) {
        if !self.quiet {
            eprintln!("warning: {message}");
        }
    }
    fn finish(&mut self, status: SqpStatus, message: &str) {
        if !self.quiet {
            eprintln!(
                "SQP finished: {status:?}{}",
                if message.is_empty() {
                    String::new()
                } else {
                    format!(" — {message}")
                }
            );
        }
    }
}

/// Discards everything.
pub struct Silent;
impl Observer for Silent {}
