//! How a subproblem solve ended, and why one failed.

use clarabel::solver::SolverStatus;

/// How Clarabel ended a subproblem (its statuses, under the names it gives them); the
/// active-set solves (polishing, the warm start, the face steps) report `Solved`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    Solved,
    AlmostSolved,
    PrimalInfeasible,
    AlmostPrimalInfeasible,
    DualInfeasible,
    AlmostDualInfeasible,
    MaxIterations,
    MaxTime,
    NumericalError,
    InsufficientProgress,
    /// Not solved, for another reason (Clarabel's `Unsolved` or a callback's termination).
    Unsolved,
}

impl QpStatus {
    /// Solved to Clarabel's tolerances or to its reduced ones.
    pub fn is_solved(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }

    /// The subproblem (without slacks) has no feasible point, perhaps to reduced accuracy.
    pub fn is_infeasible(self) -> bool {
        matches!(
            self,
            QpStatus::PrimalInfeasible | QpStatus::AlmostPrimalInfeasible
        )
    }
}

impl From<SolverStatus> for QpStatus {
    fn from(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible => QpStatus::PrimalInfeasible,
            SolverStatus::AlmostPrimalInfeasible => QpStatus::AlmostPrimalInfeasible,
            SolverStatus::DualInfeasible => QpStatus::DualInfeasible,
            SolverStatus::AlmostDualInfeasible => QpStatus::AlmostDualInfeasible,
            SolverStatus::MaxIterations => QpStatus::MaxIterations,
            SolverStatus::MaxTime => QpStatus::MaxTime,
            SolverStatus::NumericalError => QpStatus::NumericalError,
            SolverStatus::InsufficientProgress => QpStatus::InsufficientProgress,
            _ => QpStatus::Unsolved,
        }
    }
}

/// Why Clarabel did not take a subproblem's data.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct QpError(pub String);

/// Why an active-set solve (polishing, the warm start, a face step, the least-squares
/// multipliers, the projection) gave no answer; the caller then falls back to another way.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum FaceError {
    #[error("the interior-point answer uses its slacks")]
    Slacks,
    #[error("the active-set passes did not settle")]
    NotSettled,
    #[error("the active set changed by {0} constraints at once")]
    Churn(usize),
    #[error("the face's solution is not a KKT point of the subproblem")]
    NotKkt,
    #[error("the subproblem has nonzero Hessian values the face systems leave out")]
    OffPattern,
    #[error("the face's KKT matrix could not be factorised")]
    Factorisation,
    #[error("the face's solve left a relative residual of {0:.1e}")]
    Residual(f64),
    #[error("the dual active-set method ran out of steps")]
    Steps,
    #[error("an added constraint's multiplier took the wrong sign")]
    WrongSign,
    #[error("no face has been factorised")]
    NoFace,
}
