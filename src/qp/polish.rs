//! Active-set polishing of an interior-point QP solution (OSQP polishes its ADMM iterates the
//! same way).
//!
//! Clarabel's tolerances are relative to the norms of the data, and an elastic subproblem's
//! data include the penalty on every slack: its answers carry errors of about `tol · ‖q‖`,
//! which the SQP would see as a floor on its dual residual. The interior-point solution does
//! (nearly) identify the active set, though; from it, a few primal-dual active-set passes
//! settle on the right face, and solving the equality-constrained KKT system of that face
//!
//! ```text
//! [ H + δI   J_Aᵀ ] [ d ]   [ −g      ]
//! [ J_A      0    ] [ y ] = [ t_A − c ]
//! ```
//!
//! with a direct sparse factorisation gives the step and multipliers to rounding error. The
//! polished point is kept only if it is a KKT point of the whole subproblem: inactive rows and
//! free variables within their bounds, multipliers of the right signs. Otherwise the
//! interior-point answer stands.

use super::face::{Active, FEAS_TOL};
use super::face_kkt::MAX_BORDER;
use super::{ElasticQp, FaceError, QpData, QpSolution, QpStatus};

/// Active-set corrections tried before the interior-point answer is kept as it is.
const MAX_PASSES: usize = 8;

/// How many constraints are in one of two active sets (both sorted by index) and not the
/// other, or on another side.
fn changed(a: &[Active], b: &[Active]) -> usize {
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].index.cmp(&b[j].index) {
            std::cmp::Ordering::Less => (i, n) = (i + 1, n + 1),
            std::cmp::Ordering::Greater => (j, n) = (j + 1, n + 1),
            std::cmp::Ordering::Equal => {
                n += usize::from(a[i] != b[j]);
                (i, j) = (i + 1, j + 1);
            }
        }
    }
    n + (a.len() - i) + (b.len() - j)
}

impl ElasticQp {
    /// The exact solution of `q` found from the interior-point solution `sol` by a few passes
    /// of a primal-dual active-set method (Hintermüller, Ito and Kunisch 2002), or `None` if
    /// they do not settle on a KKT point of `q` (or `sol` used its slacks).
    ///
    /// When the exact face step runs past the step box (weakly curved directions, such as the
    /// oscillating midpoint controls of Hermite–Simpson), the passes do not settle and the
    /// interior-point answer stands.
    pub fn polish(&mut self, q: &QpData, sol: &QpSolution) -> Result<QpSolution, FaceError> {
        self.new_face_generation();
        if sol.s.iter().any(|&s| s > FEAS_TOL) {
            return Err(FaceError::Slacks);
        }
        let (mut d, mut lambda, mut z) = (sol.d.clone(), sol.lambda.clone(), sol.z.clone());
        let mut last: Option<Vec<Active>> = None;
        let mut last_change = 0;
        for _ in 0..MAX_PASSES {
            let active = self.predicted_active(q, &d, &lambda, &z);
            if let Some(l) = &last {
                // Passes that settle change fewer constraints each time, and few: a change
                // beyond a border's size, at the first pass or growing, means a face step far
                // past the subproblem's solution (thousands of constraints by the third pass),
                // and each such face a new factorisation; passes that settle change about a
                // dozen at most: give up at once.
                let change = changed(l, &active);
                if change > MAX_BORDER && change > last_change {
                    return Err(FaceError::Churn(change));
                }
                last_change = change;
            }
            if last.as_ref() == Some(&active) {
                if !self.is_kkt_point(q, &active, &d, &lambda, &z) {
                    return Err(FaceError::NotKkt);
                }
                return Ok(QpSolution {
                    d: (0..self.n).map(|j| d[j].clamp(q.lb[j], q.ub[j])).collect(),
                    s: vec![0.0; self.m],
                    lambda,
                    z,
                    iterations: sol.iterations,
                    status: QpStatus::Solved,
                });
            }
            (d, lambda, z) = self.solve_face(q, &active)?;
            last = Some(active);
        }
        Err(FaceError::NotSettled)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::face::Side;
    use crate::qp::face::test_data as data;

    #[test]
    fn polished_solution_is_exact_and_keeps_the_active_set() {
        // min ½(d0² + d1²) − d1  s.t.  d0 + d1 = 1,  d1 ≤ 0.25
        // → d = (0.75, 0.25); stationarity gives λ_eq = −0.75, λ_ub = 1.5.
        let mut qp = ElasticQp::new(
            2,
            2,
            &[(0, 0), (1, 1)],
            &[(0, 0), (0, 1), (1, 1)],
            &[0.0, f64::NEG_INFINITY],
            &[0.0, 0.25],
        );
        let cl = [0.0, f64::NEG_INFINITY];
        let q = data(
            &[1.0, 1.0],
            &[0.0, -1.0],
            &[1.0, 1.0, 1.0],
            &[-1.0, 0.0],
            &cl,
            &[0.0, 0.25],
            &[-10.0, -10.0],
            &[10.0, 10.0],
        );
        let sol = qp.solve(&q).unwrap();
        assert!((sol.d[0] - 0.75).abs() < 1e-4, "{:?}", sol.d);
        let p = qp.polish(&q, &sol).expect("polishes");
        assert!((p.d[0] - 0.75).abs() < 1e-14 && (p.d[1] - 0.25).abs() < 1e-14);
        assert!((p.lambda[0] + 0.75).abs() < 1e-14, "{:?}", p.lambda);
        assert!((p.lambda[1] - 1.5).abs() < 1e-14, "{:?}", p.lambda);
        assert!(p.z.iter().all(|&z| z == 0.0));
    }

    #[test]
    fn a_wrong_active_set_is_corrected_and_slacks_are_not_polished() {
        // min ½(d0² + d1²) − d1  s.t.  d0 + d1 = 1,  d0 ≥ 0.9: the bound is active with
        // z0 = −1.8. Starting from a point claiming the upper bound d0 ≤ 10 instead, the
        // active-set passes find the true solution.
        let mut qp = ElasticQp::new(2, 1, &[(0, 0), (1, 1)], &[(0, 0), (0, 1)], &[0.0], &[0.0]);
        let q = data(
            &[1.0, 1.0],
            &[0.0, -1.0],
            &[1.0, 1.0],
            &[-1.0],
            &[0.0],
            &[0.0],
            &[0.9, -10.0],
            &[10.0, 10.0],
        );
        let fake = QpSolution {
            d: vec![0.9, 0.1],
            s: vec![0.0],
            lambda: vec![-0.9],
            z: vec![-1.0, 0.0],
            iterations: 1,
            status: QpStatus::Solved,
        };
        let wrong = QpSolution {
            z: vec![1.0, 0.0],
            d: vec![10.0, -9.0],
            ..fake.clone()
        };
        for start in [&fake, &wrong] {
            let p = qp.polish(&q, start).expect("a true KKT point");
            assert!((p.d[0] - 0.9).abs() < 1e-14 && (p.z[0] + 1.8).abs() < 1e-12);
            assert!((p.lambda[0] - 0.9).abs() < 1e-12, "{:?}", p.lambda);
        }
        let elastic = QpSolution {
            s: vec![0.5],
            ..fake.clone()
        };
        assert!(qp.polish(&q, &elastic).is_err());
    }

    #[test]
    fn changed_counts_constraints_added_dropped_or_moved_to_the_other_side() {
        let at = |index, side| Active {
            index,
            target: 0.0,
            side,
        };
        let a = [at(0, Side::Equal), at(2, Side::Upper), at(5, Side::Lower)];
        let b = [at(0, Side::Equal), at(2, Side::Lower), at(7, Side::Upper)];
        // 2 changed side, 5 dropped, 7 added.
        assert_eq!(changed(&a, &b), 3);
        assert_eq!(changed(&b, &a), 3);
        assert_eq!(changed(&a, &a), 0);
        assert_eq!(changed(&a, &[]), 3);
    }
}
