//! Solves of a face with H = I: the least-squares multipliers of a point, and the shortest
//! step onto its linearised constraints.

use super::face::{Active, FACE_RESIDUAL, Iterate, Side};
use super::{ElasticQp, FaceError, QpData};

/// The residual a projection keeps, relative to the right-hand side: it is kept only if the
/// point it reaches is a KKT point, and there the face is that of a stationary point, often
/// degenerate (refinement can stall near 1e-8 on a singular arc), where a less accurate step
/// still does.
const PROJECTION_RESIDUAL: f64 = 1e-6;

impl ElasticQp {
    /// Least-squares multipliers of the equality rows at the point of `q`: with those of the
    /// rows within `tol` of a bound and of the bounds within `tol` of zero, the ones that
    /// minimise `‖g + Jᵀλ + z‖` (from the KKT system of that face with H = I). The
    /// inequalities' are returned as zero (and the bounds' are not returned), as IPOPT
    /// initialises only the equalities' this way: started too, they can take a singular arc
    /// to the iteration limit. `q.h` and `q.delta` are not used. `None` if the system
    /// cannot be solved.
    pub fn least_squares_multipliers(
        &mut self,
        q: &QpData,
        tol: f64,
    ) -> Result<Vec<f64>, FaceError> {
        self.new_face_generation();
        let (n, m) = (self.n, self.m);
        let near = |v: f64, b: f64| b.is_finite() && (v - b).abs() <= tol * b.abs().max(1.0);
        let mut active = Vec::new();
        for i in 0..m {
            let side = if q.cl[i] == q.cu[i] {
                Side::Equal
            } else if near(q.c[i], q.cu[i]) {
                Side::Upper
            } else if near(q.c[i], q.cl[i]) {
                Side::Lower
            } else {
                continue;
            };
            // Targets at the constraint's value: the system then asks nothing of d but to
            // keep the face, and its multipliers are the least-squares ones.
            active.push(Active {
                index: i,
                target: q.c[i],
                side,
            });
        }
        for j in 0..n {
            let side = if near(0.0, q.ub[j]) {
                Side::Upper
            } else if near(0.0, q.lb[j]) {
                Side::Lower
            } else {
                continue;
            };
            active.push(Active {
                index: m + j,
                target: 0.0,
                side,
            });
        }
        let (_, mut lambda, _) = self.unit_face(q, q.g, &active, FACE_RESIDUAL)?;
        for a in active
            .iter()
            .filter(|a| a.index < m && a.side != Side::Equal)
        {
            lambda[a.index] = 0.0;
        }
        Ok(lambda)
    }

    /// The shortest step onto the linearisation, at the point of `q`, of its equality rows
    /// and of the rows it violates, each at its bound: a Newton step for feasibility alone,
    /// which moves a point as little as the constraints allow. (Not onto the rows and bounds
    /// merely near theirs: at a stationary point of a singular arc they make the face
    /// degenerate, and the step then spoils the stationarity.) The variables' bounds are not
    /// imposed; `q.g`, `q.h`, `q.delta`, `q.lb` and `q.ub` are not used. `None` if the system
    /// cannot be solved.
    pub fn projection(&mut self, q: &QpData) -> Result<Vec<f64>, FaceError> {
        self.new_face_generation();
        let active: Vec<Active> = (0..self.m)
            .filter_map(|i| {
                let (side, target) = if q.cl[i] == q.cu[i] {
                    (Side::Equal, q.cl[i])
                } else if q.c[i] > q.cu[i] {
                    (Side::Upper, q.cu[i])
                } else if q.c[i] < q.cl[i] {
                    (Side::Lower, q.cl[i])
                } else {
                    return None;
                };
                Some(Active {
                    index: i,
                    target,
                    side,
                })
            })
            .collect();
        let (d, _, _) = self.unit_face(q, &vec![0.0; self.n], &active, PROJECTION_RESIDUAL)?;
        Ok(d)
    }

    /// The solution of `active`'s face of `q` with H = I (`q.h` and `q.delta` replaced) and
    /// the gradient `g`, kept with a relative residual up to `max_residual`.
    fn unit_face(
        &mut self,
        q: &QpData,
        g: &[f64],
        active: &[Active],
        max_residual: f64,
    ) -> Result<Iterate, FaceError> {
        let zeros = vec![0.0; self.hess.len()];
        let unit = QpData {
            h: &zeros,
            g,
            delta: 1.0,
            ..*q
        };
        self.face_solution_within(&unit, active, false, max_residual)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::face::test_data as data;

    #[test]
    fn least_squares_multipliers_fit_the_gradient_on_the_active_face() {
        // Rows: d0 + d1 + d2 = 0, d0 ≤ 1, d2 ≤ 5 (inactive); d2 ≥ 0 at its bound, so that
        // z2 takes the third component of g + Jᵀλ + z = 0. With the second row at its bound
        // its multiplier takes the first component and λ0 = −g1 = −2; off its bound, λ0 fits
        // the first two, −(g0 + g1)/2 = −1.5. Only the equality's multiplier is returned.
        let jac = [(0, 0), (0, 1), (0, 2), (1, 0), (2, 2)];
        let (cl, cu) = ([0.0, f64::NEG_INFINITY, f64::NEG_INFINITY], [0.0, 1.0, 5.0]);
        let mut qp = ElasticQp::new(3, 3, &[(0, 0), (1, 1), (2, 2)], &jac, &cl, &cu);
        for (c1, lambda0) in [(1.0, -2.0), (0.5, -1.5)] {
            let c = [0.0, c1, 2.0];
            let q = data(
                &[0.0; 3],
                &[1.0, 2.0, 5.0],
                &[1.0; 5],
                &c,
                &cl,
                &cu,
                &[-1.0, -1.0, 0.0],
                &[1.0, 1.0, 1.0],
            );
            let lambda = qp.least_squares_multipliers(&q, 1e-9).unwrap();
            assert!((lambda[0] - lambda0).abs() < 1e-10, "{lambda:?}");
            assert_eq!((lambda[1], lambda[2]), (0.0, 0.0));
        }
    }

    #[test]
    fn the_projection_is_the_shortest_step_onto_the_equalities_and_violated_rows() {
        // Rows: d0 + d1 = 1 (at 0.8: 0.2 short), d0 ≤ 0.5 and d1 ≤ 5 (inactive). With the
        // second row within its bound only the equality counts: d = (0.1, 0.1). Past its
        // bound (0.6) it joins at 0.5: d0 = −0.1, then d1 = 0.3.
        let jac = [(0, 0), (0, 1), (1, 0), (2, 1)];
        let (cl, cu) = ([1.0, f64::NEG_INFINITY, f64::NEG_INFINITY], [1.0, 0.5, 5.0]);
        let mut qp = ElasticQp::new(2, 3, &[(0, 0), (1, 1)], &jac, &cl, &cu);
        for (c1, expected) in [(0.4, [0.1, 0.1]), (0.6, [-0.1, 0.3])] {
            let c = [0.8, c1, 1.0];
            let q = data(
                &[7.0; 2],
                &[3.0, -4.0],
                &[1.0; 4],
                &c,
                &cl,
                &cu,
                &[-1.0; 2],
                &[1.0; 2],
            );
            let d = qp.projection(&q).unwrap();
            assert!(
                d.iter().zip(&expected).all(|(a, b)| (a - b).abs() < 1e-12),
                "{d:?}"
            );
        }
    }
}
