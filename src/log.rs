//! The command line's iteration log: an [`Observer`] that prints to standard error.

use crate::sqp::{IterationLog, Observer, SqpStatus};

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
    fn note(&mut self, message: &str) {
        if !self.quiet {
            eprintln!("{message}");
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
