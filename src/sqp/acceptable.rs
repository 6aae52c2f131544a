//! Ending a solve that no longer makes progress at an acceptable point (IPOPT's
//! `acceptable_iter`, adapted to a solver that returns its best iterate).
//!
//! The solve ends `Acceptable` when its best iterate meets `acceptable_tol`, lies at least
//! [`ACCEPTABLE_ITER`] iterations back, and the current iterate and the `ACCEPTABLE_ITER`
//! before it are all feasible within `acceptable_tol`. A solve near a flat optimum can take
//! accepted steps of rounding size for hundreds of iterations, none better; on a singular
//! arc the iterates stay feasible with a dual residual stuck far above `tol`. The
//! feasibility of every one of those iterates matters: a solve can have an acceptable best
//! iterate and then converge through less feasible iterates that still lower the
//! objective, and ending it at the first would return an objective short of the optimum.

/// Iterates without a better one after which a stalled solve ends (IPOPT's default too).
pub(super) const ACCEPTABLE_ITER: usize = 15;

/// Whether the solve has stalled: `primal` holds the primal residual of every iterate so far,
/// the current one last; `best` is the iteration and the largest KKT residual of the best
/// iterate.
pub(super) fn stalled(
    primal: impl DoubleEndedIterator<Item = f64> + ExactSizeIterator,
    (best_iter, best_kkt): (usize, f64),
    acceptable_tol: f64,
) -> bool {
    let iter = primal.len() - 1;
    best_kkt <= acceptable_tol
        && iter >= best_iter + ACCEPTABLE_ITER
        && primal
            .rev()
            .take(ACCEPTABLE_ITER + 1)
            .all(|p| p <= acceptable_tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first iteration at which iterates 0, 1, … with these primal residuals count as
    /// stalled, the best one fixed.
    fn fires_at(primal: &[f64], best: (usize, f64)) -> Option<usize> {
        (0..primal.len()).find(|&k| stalled(primal[..=k].iter().copied(), best, 1e-6))
    }

    #[test]
    fn feasible_iterates_without_a_better_one_end_the_solve_after_fifteen() {
        let primal = vec![1e-9; 40];
        assert_eq!(fires_at(&primal, (3, 1e-7)), Some(3 + ACCEPTABLE_ITER));
    }

    #[test]
    fn infeasible_iterates_after_an_acceptable_best_one_do_not() {
        // The best iterate is acceptable, the later ones are not feasible to 1e-6 though
        // they still lower the objective.
        let mut primal = vec![1e-9; 5];
        primal.extend((0..40).map(|k| if k % 4 == 0 { 1e-7 } else { 1e-5 }));
        assert_eq!(fires_at(&primal, (4, 1e-7)), None);
        // Once they are feasible again, fifteen more of them are needed.
        primal.extend(vec![1e-9; 20]);
        assert_eq!(fires_at(&primal, (4, 1e-7)), Some(45 + ACCEPTABLE_ITER));
    }

    #[test]
    fn a_best_iterate_outside_the_acceptable_tolerance_never_ends_the_solve() {
        let primal = vec![1e-9; 40];
        assert_eq!(fires_at(&primal, (0, 1e-3)), None);
    }
}
