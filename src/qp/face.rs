//! What every face solve shares: the active constraints of a face, the tests of a face's
//! solution, and the solution of a face's KKT system
//!
//! ```text
//! [ H + δI   J_Aᵀ ] [ d ]   [ −g      ]
//! [ J_A      0    ] [ y ] = [ t_A − c ]
//! ```
//!
//! by the bordered factorisations of `face_kkt.rs`, refined iteratively against the matrix
//! without regularisation. Polishing (`polish.rs`), the blocked face step (`blocked.rs`),
//! the least-squares multipliers and the projection (`multipliers.rs`) and the dual
//! active-set method (`active_set.rs`) are built on it.

use super::face_kkt::FaceKkt;
use super::{ElasticQp, FaceError, QpData};

/// Feasibility tolerance of a polished step (scaled units).
pub(super) const FEAS_TOL: f64 = 1e-9;
/// Iterative refinement of a face solve stops at this residual, relative to the right-hand
/// side: one solve mostly leaves 1e-14 to 1e-13, and refining that further is most of the
/// cost of the face solves.
pub(super) const REFINE_TOL: f64 = 1e-12;
/// A face solution is kept only with a residual this small, relative to the right-hand side.
pub(super) const FACE_RESIDUAL: f64 = 1e-10;
/// Largest proximal-point correction, relative to the step, that a face solve
/// (`solve_face`: polishing, the blocked face step) takes.
const PROX_PERTURBATION: f64 = 1e-2;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Side {
    Lower,
    Upper,
    Equal,
}

/// One active constraint of the polishing system: a Jacobian row or a bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Active {
    /// Constraint row, or `m + j` for the bound of variable `j`.
    pub(super) index: usize,
    pub(super) target: f64,
    pub(super) side: Side,
}

/// How far past `bound` a value may lie and still count as within it.
pub(super) fn feas_tol(bound: f64) -> f64 {
    FEAS_TOL * bound.abs().max(1.0)
}

/// Multipliers this small (relative to the largest, and at least to 1) count as zero.
pub(super) fn sign_tol(lambda: &[f64], z: &[f64]) -> f64 {
    1e-10 * lambda.iter().chain(z).fold(1.0_f64, |a, v| a.max(v.abs()))
}

/// The multiplier of `a` (`m` constraint rows), oriented so that it is nonnegative when of
/// the right sign; +∞ for an equality, which takes either.
pub(super) fn oriented(a: &Active, m: usize, lambda: &[f64], z: &[f64]) -> f64 {
    let y = if a.index < m {
        lambda[a.index]
    } else {
        z[a.index - m]
    };
    match a.side {
        Side::Upper => y,
        Side::Lower => -y,
        Side::Equal => f64::INFINITY,
    }
}

/// The side of `lo ≤ v ≤ hi` a primal-dual active-set method predicts active from the value
/// `v` and multiplier `y` (positive on the upper side): the sign of `y + (v − bound)`.
pub(super) fn predicted(y: f64, v: f64, lo: f64, hi: f64) -> Option<(Side, f64)> {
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
    /// Starts a new generation of the face systems' subproblem: each public method that
    /// solves faces calls it first, since between calls other values may take the place of
    /// the last subproblem's.
    pub(super) fn new_face_generation(&mut self) {
        self.generation += 1;
    }

    pub(super) fn linearised(&self, q: &QpData, d: &[f64]) -> Vec<f64> {
        let mut v = q.c.to_vec();
        for (k, &(r, c)) in self.jac.iter().enumerate() {
            v[r] += q.j[k] * d[c];
        }
        v
    }

    pub(super) fn predicted_active(
        &self,
        q: &QpData,
        d: &[f64],
        lambda: &[f64],
        z: &[f64],
    ) -> Vec<Active> {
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
    pub(super) fn is_kkt_point(
        &self,
        q: &QpData,
        active: &[Active],
        d: &[f64],
        lambda: &[f64],
        z: &[f64],
    ) -> bool {
        let tol = sign_tol(lambda, z);
        let signs_ok = active
            .iter()
            .all(|a| oriented(a, self.m, lambda, z) >= -tol);
        let within = |v: f64, lo: f64, hi: f64| v >= lo - feas_tol(lo) && v <= hi + feas_tol(hi);
        let cd = self.linearised(q, d);
        signs_ok
            && (0..self.m).all(|i| within(cd[i], q.cl[i], q.cu[i]))
            && (0..self.n).all(|j| within(d[j], q.lb[j], q.ub[j]))
    }

    /// Solves the KKT system of `q` with the `active` constraints as equalities; returns the
    /// step and the multipliers (zero for inactive constraints).
    pub(super) fn solve_face(
        &mut self,
        q: &QpData,
        active: &[Active],
    ) -> Result<Iterate, FaceError> {
        self.face_solution(q, active, true)
    }

    /// [`Self::solve_face`], with the proximal-point pass that removes δ where it changes the
    /// step by at most [`PROX_PERTURBATION`] (`proximal`), or the solution of the system with
    /// δ as it is.
    pub(super) fn face_solution(
        &mut self,
        q: &QpData,
        active: &[Active],
        proximal: bool,
    ) -> Result<Iterate, FaceError> {
        self.face_solution_within(q, active, proximal, FACE_RESIDUAL)
    }

    /// [`Self::face_solution`], kept with a relative residual up to `max_residual`.
    pub(super) fn face_solution_within(
        &mut self,
        q: &QpData,
        active: &[Active],
        proximal: bool,
        max_residual: f64,
    ) -> Result<Iterate, FaceError> {
        let (n, m) = (self.n, self.m);
        let generation = self.generation;
        let dim = n + active.len();
        let kkt = self
            .face_kkt
            .get_or_insert_with(|| FaceKkt::new(n, m, (&self.hess, &self.face_hess), &self.jac));
        kkt.prepare(q, active, generation)?;
        let mut rhs = vec![0.0; dim];
        rhs[..n].iter_mut().zip(q.g).for_each(|(r, g)| *r = -g);
        for (k, a) in active.iter().enumerate() {
            rhs[n + k] = if a.index < m {
                a.target - q.c[a.index]
            } else {
                a.target
            };
        }
        let mut x = rhs.clone();
        kkt.solve(&mut x);
        let scale = rhs.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
        // The residual of the face's system without the regularisation.
        let mut pos = vec![usize::MAX; m + n];
        active
            .iter()
            .enumerate()
            .for_each(|(p, a)| pos[a.index] = p);
        let jac = &self.jac;
        let residual = |kkt: &FaceKkt, x: &[f64]| {
            let kx = kkt.product(jac, q, &pos, x);
            let r: Vec<f64> = rhs.iter().zip(&kx).map(|(b, v)| b - v).collect();
            let rmax = r.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            (r, rmax)
        };
        let mut passes = 0;
        let rmax = loop {
            let (mut r, rmax) = residual(kkt, &x);
            if !rmax.is_finite() || rmax <= REFINE_TOL * scale || passes == 3 {
                break rmax;
            }
            kkt.solve(&mut r);
            x.iter_mut().zip(&r).for_each(|(x, r)| *x += r);
            passes += 1;
        };
        if rmax.is_nan() || rmax > max_residual * scale {
            return Err(FaceError::Residual(rmax / scale));
        }
        if proximal {
            kkt.proximal_pass(q.delta, &mut x, PROX_PERTURBATION);
        }
        Ok(unpack(n, m, active, x))
    }

    /// `x`, the solution with δ of `active`'s face (the last face solved), with the
    /// proximal-point pass however large it is.
    pub(super) fn with_proximal_pass(
        &mut self,
        q: &QpData,
        active: &[Active],
        x: &Iterate,
    ) -> Result<Iterate, FaceError> {
        let (n, m) = (self.n, self.m);
        let generation = self.generation;
        let kkt = self.face_kkt.as_mut().ok_or(FaceError::NoFace)?;
        // (`prepare` finds the face's factors and border as the last solve left them.)
        kkt.prepare(q, active, generation)?;
        let mut full = x.0.clone();
        full.extend(active.iter().map(|a| {
            if a.index < m {
                x.1[a.index]
            } else {
                x.2[a.index - m]
            }
        }));
        kkt.proximal_pass(q.delta, &mut full, f64::INFINITY);
        Ok(unpack(n, m, active, full))
    }
}

/// A face's step and multipliers (zero for inactive constraints).
pub(super) type Iterate = (Vec<f64>, Vec<f64>, Vec<f64>);

/// The step and the multipliers of a face's solution `x` (the variables, then the active
/// indices in `active`'s order).
fn unpack(n: usize, m: usize, active: &[Active], mut x: Vec<f64>) -> Iterate {
    let mut lambda = vec![0.0; m];
    let mut z = vec![0.0; n];
    for (k, a) in active.iter().enumerate() {
        if a.index < m {
            lambda[a.index] = x[n + k];
        } else {
            z[a.index - m] = x[n + k];
        }
    }
    x.truncate(n);
    (x, lambda, z)
}

#[cfg(test)]
#[allow(clippy::too_many_arguments)]
pub(super) fn test_data<'a>(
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
