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

use super::{ElasticQp, QpData, QpSolution};
use clarabel::solver::SolverStatus;
use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};

/// Feasibility tolerance of a polished step (scaled units).
const FEAS_TOL: f64 = 1e-9;
/// Regularisation of the constraint block, removed again by iterative refinement: it keeps the
/// factorisation defined when active rows are nearly dependent.
const REG: f64 = 1e-12;
/// Active-set corrections tried before the interior-point answer is kept as it is.
const MAX_PASSES: usize = 8;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Side {
    Lower,
    Upper,
    Equal,
}

/// One active constraint of the polishing system: a Jacobian row or a bound.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Active {
    /// Constraint row, or `m + j` for the bound of variable `j`.
    index: usize,
    target: f64,
    side: Side,
}

/// The side of `lo ≤ v ≤ hi` a primal-dual active-set method predicts active from the value
/// `v` and multiplier `y` (positive on the upper side): the sign of `y + (v − bound)`.
fn predicted(y: f64, v: f64, lo: f64, hi: f64) -> Option<(Side, f64)> {
    if lo == hi {
        Some((Side::Equal, lo))
    } else if hi.is_finite() && y + (v - hi) > 0.0 {
        Some((Side::Upper, hi))
    } else if lo.is_finite() && y + (v - lo) < 0.0 {
        Some((Side::Lower, lo))
    } else {
        None
    }
}

impl ElasticQp {
    /// The exact solution of `q` found from the interior-point solution `sol` by a few passes
    /// of a primal-dual active-set method (Hintermüller, Ito and Kunisch 2002), or `None` if
    /// they do not settle on a KKT point of `q` (or `sol` used its slacks).
    ///
    /// When the exact face step runs past the step box (weakly curved directions, such as the
    /// oscillating midpoint controls of Hermite–Simpson), the passes do not settle and the
    /// interior-point answer stands.
    pub fn polish(&self, q: &QpData, sol: &QpSolution) -> Option<QpSolution> {
        if sol.s.iter().any(|&s| s > FEAS_TOL) {
            return None;
        }
        let (mut d, mut lambda, mut z) = (sol.d.clone(), sol.lambda.clone(), sol.z.clone());
        let mut last: Option<Vec<Active>> = None;
        for _ in 0..MAX_PASSES {
            let active = self.predicted_active(q, &d, &lambda, &z);
            if last.as_ref() == Some(&active) {
                return self
                    .is_kkt_point(q, &active, &d, &lambda, &z)
                    .then(|| QpSolution {
                        d: (0..self.n).map(|j| d[j].clamp(q.lb[j], q.ub[j])).collect(),
                        s: vec![0.0; self.m],
                        lambda,
                        z,
                        iterations: sol.iterations,
                        status: SolverStatus::Solved,
                    });
            }
            (d, lambda, z) = self.solve_face(q, &active)?;
            last = Some(active);
        }
        None
    }

    fn linearised(&self, q: &QpData, d: &[f64]) -> Vec<f64> {
        let mut v = q.c.to_vec();
        for (k, &(r, c)) in self.jac.iter().enumerate() {
            v[r] += q.j[k] * d[c];
        }
        v
    }

    fn predicted_active(&self, q: &QpData, d: &[f64], lambda: &[f64], z: &[f64]) -> Vec<Active> {
        let cd = self.linearised(q, d);
        let rows = (0..self.m).filter_map(|i| {
            predicted(lambda[i], cd[i], q.cl[i], q.cu[i]).map(|(side, target)| Active {
                index: i,
                target,
                side,
            })
        });
        let bounds = (0..self.n).filter_map(|j| {
            predicted(z[j], d[j], q.lb[j], q.ub[j]).map(|(side, target)| Active {
                index: self.m + j,
                target,
                side,
            })
        });
        rows.chain(bounds).collect()
    }

    /// Multipliers of the right signs, inactive rows and free variables within bounds.
    fn is_kkt_point(
        &self,
        q: &QpData,
        active: &[Active],
        d: &[f64],
        lambda: &[f64],
        z: &[f64],
    ) -> bool {
        let mult_max = lambda.iter().chain(z).fold(1.0_f64, |a, v| a.max(v.abs()));
        let sign_tol = 1e-10 * mult_max;
        let signs_ok = active.iter().all(|a| {
            let y = if a.index < self.m {
                lambda[a.index]
            } else {
                z[a.index - self.m]
            };
            match a.side {
                Side::Equal => true,
                Side::Upper => y >= -sign_tol,
                Side::Lower => y <= sign_tol,
            }
        });
        let within = |v: f64, lo: f64, hi: f64| {
            v >= lo - FEAS_TOL * lo.abs().max(1.0) && v <= hi + FEAS_TOL * hi.abs().max(1.0)
        };
        let cd = self.linearised(q, d);
        signs_ok
            && (0..self.m).all(|i| within(cd[i], q.cl[i], q.cu[i]))
            && (0..self.n).all(|j| within(d[j], q.lb[j], q.ub[j]))
    }

    /// Solves the KKT system of `q` with the `active` constraints as equalities; returns the
    /// step and the multipliers (zero for inactive constraints).
    #[allow(clippy::type_complexity)]
    fn solve_face(&self, q: &QpData, active: &[Active]) -> Option<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let (n, m) = (self.n, self.m);
        let na = active.len();
        let dim = n + na;
        let mut trip = Vec::with_capacity(2 * q.h.len() + n + 2 * self.jac.len() + 3 * na);
        for (&(i, j), &v) in self.hess.iter().zip(q.h) {
            trip.push(Triplet::new(i, j, v));
            if i != j {
                trip.push(Triplet::new(j, i, v));
            }
        }
        for j in 0..n {
            trip.push(Triplet::new(j, j, q.delta));
        }
        let mut slot = vec![usize::MAX; m];
        for (k, a) in active.iter().enumerate() {
            if a.index < m {
                slot[a.index] = n + k;
            } else {
                let j = a.index - m;
                trip.push(Triplet::new(n + k, j, 1.0));
                trip.push(Triplet::new(j, n + k, 1.0));
            }
        }
        for (k, &(r, c)) in self.jac.iter().enumerate() {
            if slot[r] != usize::MAX {
                trip.push(Triplet::new(slot[r], c, q.j[k]));
                trip.push(Triplet::new(c, slot[r], q.j[k]));
            }
        }
        trip.extend((0..na).map(|k| Triplet::new(n + k, n + k, -REG)));
        let reg = SparseColMat::<usize, f64>::try_new_from_triplets(dim, dim, &trip).ok()?;
        let lu = reg.as_ref().sp_lu().ok()?;
        let mut rhs = Mat::<f64>::zeros(dim, 1);
        for j in 0..n {
            rhs[(j, 0)] = -q.g[j];
        }
        for (k, a) in active.iter().enumerate() {
            rhs[(n + k, 0)] = if a.index < m {
                a.target - q.c[a.index]
            } else {
                a.target
            };
        }
        let mut x = rhs.clone();
        lu.solve_in_place(x.as_mut());
        let scale = (0..dim).fold(1.0_f64, |a, i| a.max(rhs[(i, 0)].abs()));
        // Residual of the system without the regularisation: K x = K_reg x + REG·y.
        let residual = |x: &Mat<f64>| {
            let mut r = &rhs - reg.as_ref() * x;
            for k in 0..na {
                r[(n + k, 0)] -= REG * x[(n + k, 0)];
            }
            let rmax = (0..dim).fold(0.0_f64, |a, i| a.max(r[(i, 0)].abs()));
            (r, rmax)
        };
        for _ in 0..3 {
            let (mut r, rmax) = residual(&x);
            if !rmax.is_finite() || rmax <= 1e-14 * scale {
                break;
            }
            lu.solve_in_place(r.as_mut());
            x += &r;
        }
        let (_, rmax) = residual(&x);
        if rmax.is_nan() || rmax > 1e-10 * scale {
            return None;
        }
        let d = (0..n).map(|j| x[(j, 0)]).collect();
        let mut lambda = vec![0.0; m];
        let mut z = vec![0.0; n];
        for (k, a) in active.iter().enumerate() {
            if a.index < m {
                lambda[a.index] = x[(n + k, 0)];
            } else {
                z[a.index - m] = x[(n + k, 0)];
            }
        }
        Some((d, lambda, z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[allow(clippy::too_many_arguments)]
    fn data<'a>(
        h: &'a [f64],
        g: &'a [f64],
        j: &'a [f64],
        c: &'a [f64],
        cl: &'a [f64],
        cu: &'a [f64],
        lb: &'a [f64],
        ub: &'a [f64],
    ) -> QpData<'a> {
        QpData {
            h,
            g,
            j,
            c,
            cl,
            cu,
            lb,
            ub,
            rho: 100.0,
            delta: 0.0,
            tol: 1e-6,
        }
    }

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
        let qp = ElasticQp::new(2, 1, &[(0, 0), (1, 1)], &[(0, 0), (0, 1)], &[0.0], &[0.0]);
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
            status: SolverStatus::Solved,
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
        assert!(qp.polish(&q, &elastic).is_none());
    }
}
