//! A sparse SQP for any [`Nlp`]: elastic (ℓ1-penalised) QP subproblems solved by Clarabel
//! with the exact Hessian where it can be used (`convexify.rs`) and polished on their active
//! set, cheaper solves first where the last subproblem allows them (`shortcut.rs`), an
//! objective-free feasibility step where even the largest penalty is too small, a filter
//! line search with a second-order correction, an adaptive step box, and
//! termination on scaled KKT residuals (or at an acceptable point where the solve stalls,
//! `acceptable.rs`). A failed solve returns its best iterate.
//!
//! It knows nothing of optimal control: problems, transcriptions and multibody models are
//! all behind the [`Nlp`] trait.

mod acceptable;
mod backoff;
mod convexify;
mod filter;
mod log;
mod settings;
mod shortcut;

pub use log::{IterationLog, Observer, Silent};
pub use settings::SqpSettings;

use crate::nlp::{Derivatives, EvalError, Nlp};
use crate::qp::{ElasticQp, QpData, QpSolution};
use acceptable::ACCEPTABLE_ITER;
use clarabel::solver::SolverStatus;
use filter::{Filter, Verdict};
use serde::{Deserialize, Serialize};
use shortcut::Shortcuts;
use std::time::Instant;

/// How a solve ended. Every status comes with an iterate: the last one, or for
/// `Acceptable`, `IterationLimit` and `NumericalFailure` the best one.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SqpStatus {
    /// KKT residuals below `tol`.
    Converged,
    /// No further progress, but KKT residuals below `acceptable_tol`.
    Acceptable,
    /// `max_iter` reached.
    IterationLimit,
    /// The constraints cannot be satisfied: the linearised violation cannot be reduced even
    /// at the largest penalty.
    Infeasible,
    /// The subproblem or the line search failed.
    NumericalFailure,
}

impl SqpStatus {
    pub fn is_success(self) -> bool {
        matches!(self, SqpStatus::Converged | SqpStatus::Acceptable)
    }
}

/// Scaled KKT residuals (the termination measures) and the unscaled constraint violation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Kkt {
    pub primal: f64,
    pub dual: f64,
    pub complementarity: f64,
    /// Largest violation of a constraint or bound in the problem's own units.
    pub unscaled_violation: f64,
}

impl Kkt {
    pub fn max(&self) -> f64 {
        self.primal.max(self.dual).max(self.complementarity)
    }
}

/// One violated constraint of the final iterate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    pub index: usize,
    pub description: String,
    /// Amount in the constraint's own units.
    pub amount: f64,
}

/// The outcome of a solve.
#[derive(Clone, Debug)]
pub struct SqpResult {
    pub status: SqpStatus,
    pub x: Vec<f64>,
    /// Constraint multipliers of `f + λᵀc`.
    pub lambda: Vec<f64>,
    /// Bound multipliers.
    pub z: Vec<f64>,
    pub objective: f64,
    pub kkt: Kkt,
    pub iterations: usize,
    pub qp_iterations: usize,
    pub history: Vec<IterationLog>,
    /// The most violated constraints (largest first), empty when feasible.
    pub violations: Vec<Violation>,
    /// What went wrong and what to try, when the status is not a success.
    pub message: String,
    pub solve_seconds: f64,
}

/// The parts of a subproblem that do not change with the penalty.
#[derive(Clone, Copy)]
struct QpArgs<'a> {
    h: &'a [f64],
    g: &'a [f64],
    j: &'a [f64],
    c: &'a [f64],
    cl: &'a [f64],
    cu: &'a [f64],
    lb: &'a [f64],
    ub: &'a [f64],
    tol: f64,
}

impl<'a> QpArgs<'a> {
    fn data(&self, rho: f64, delta: f64) -> QpData<'a> {
        QpData {
            h: self.h,
            g: self.g,
            j: self.j,
            c: self.c,
            cl: self.cl,
            cu: self.cu,
            lb: self.lb,
            ub: self.ub,
            rho,
            delta,
            tol: self.tol,
        }
    }
}

/// Scaling of the NLP: `x = sx ∘ x̃`, `c̃ = wc ∘ c`, `f̃ = wf f`.
struct Scaling {
    sx: Vec<f64>,
    wc: Vec<f64>,
    wf: f64,
}

/// The state of an iterate in scaled quantities.
struct Point {
    xs: Vec<f64>,
    d: Derivatives,
    f: f64,
    c: Vec<f64>,
}

/// Iterations over which a violation that never falls by [`STALL_REDUCTION`] (relative) below
/// its value at the start of the window, at a high penalty, counts as stalled.
const STALL_WINDOW: usize = 20;
const STALL_REDUCTION: f64 = 0.05;
/// Only a large violation (scaled) can count as stalled: a slowly converging feasible solve
/// (the hang glider from its far-off final time) crawls through small ones.
const STALL_VIOLATION: f64 = 1e-2;
/// Largest shift δ (scaled) that may make the exact Hessian positive definite on a
/// subproblem's face; beyond it, the step of the clamped Hessian stands.
const FACE_MAX_SHIFT: f64 = 1e-2;
/// Least-squares initial multipliers larger than this (scaled, each times its row's largest
/// scaled Jacobian entry) are not used (IPOPT's `constr_mult_init_max`, on rows of unit
/// norm).
pub const MAX_INITIAL_MULTIPLIER: f64 = 1e3;
/// The initial penalty's factor over the largest initial multiplier (scaled).
const PENALTY_MARGIN: f64 = 2.0;
/// Constraints and bounds this close (relative, scaled) to a bound count as active for the
/// least-squares multipliers.
const NEAR_BOUND: f64 = 1e-6;
/// The subproblems' largest tolerance (Clarabel's).
const QP_TOL: f64 = 1e-7;
/// The first iteration's, when the initial point is far from feasibility.
const QP_TOL_FIRST: f64 = 1e-4;
/// Scaled violation above which the initial point counts as far from feasibility.
const FAR_VIOLATION: f64 = 1.0;
/// The proximal term (scaled) of the steps from a stationary but infeasible point.
const FEASIBILITY_PROX: f64 = 1e-4;
/// The largest proximal term (scaled) of the other steps, which falls with the KKT error, and
/// the least of the exact Hessian's warm start.
const PROX_MAX: f64 = 1e-6;

/// The best iterate so far, returned by a solve that fails.
struct Best {
    iter: usize,
    xs: Vec<f64>,
    c: Vec<f64>,
    f: f64,
    lam: Vec<f64>,
    z: Vec<f64>,
    kkt: Kkt,
}

/// Solves `nlp` from its initial point.
pub fn solve(nlp: &dyn Nlp, settings: &SqpSettings, observer: &mut dyn Observer) -> SqpResult {
    Sqp::new(nlp, settings).run(observer)
}

struct Sqp<'a> {
    nlp: &'a dyn Nlp,
    set: &'a SqpSettings,
    n: usize,
    m: usize,
    xl: Vec<f64>,
    xu: Vec<f64>,
    cl: Vec<f64>,
    cu: Vec<f64>,
    sc: Scaling,
    qp: ElasticQp,
    convex: convexify::Convexifier,
    start: Instant,
}

fn violation(c: f64, lo: f64, hi: f64) -> f64 {
    (lo - c).max(c - hi).max(0.0)
}

/// Whether the objective `f` and constraints `c` reached by a step from `f0`, `c0` are what
/// its quadratic model and linearisation predicted, to rounding: the errors relative to the
/// predicted changes, so that a short step of a nonlinear problem (whose model errors shrink
/// with its length) does not count.
fn model_is_exact(
    (f0, f, f_model): (f64, f64, f64),
    (c0, c, c_model): (&[f64], &[f64], &[f64]),
) -> bool {
    const ROUNDING: f64 = 1e-10;
    let max_abs = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0_f64, |a, x| a.max(x.abs()));
    let c_change = max_abs(&mut c0.iter().zip(c_model).map(|(a, b)| b - a));
    let c_error = max_abs(&mut c.iter().zip(c_model).map(|(a, b)| b - a));
    (f - f_model).abs() <= ROUNDING * (f_model - f0).abs() && c_error <= ROUNDING * c_change
}

/// The face of a subproblem's solution: the equality rows and the rows and bounds with
/// nonzero multipliers.
fn active_face(s: &QpSolution, cl: &[f64], cu: &[f64]) -> (Vec<bool>, Vec<bool>) {
    let ymax = s
        .lambda
        .iter()
        .chain(&s.z)
        .fold(0.0_f64, |a, v| a.max(v.abs()));
    let face = (0..cl.len())
        .map(|i| cl[i] == cu[i] || s.lambda[i].abs() > 1e-8 * ymax)
        .collect();
    let held = s.z.iter().map(|v| v.abs() > 1e-8 * ymax).collect();
    (face, held)
}

impl<'a> Sqp<'a> {
    /// The exact subproblem's solution found by the dual active-set method from `start` (the
    /// warm start; `interior` if its multipliers are an interior-point answer's): kept only if
    /// it is within the penalty and the exact Hessian `exact` is positive definite on its
    /// face, after a shift of at most [`FACE_MAX_SHIFT`] (then it is polished again with the
    /// shifted Hessian). `face` is the subproblem in the polishing passes' form.
    fn exact_warm_start(
        &mut self,
        face: &QpArgs,
        exact: &[f64],
        (start, interior): (&QpSolution, bool),
        (rho, prox): (f64, f64),
    ) -> Option<QpSolution> {
        // The dual active set can solve only faces on which this Hessian is positive definite.
        // A δ that falls with the KKT error leaves the flat directions of an optimum such as
        // lifting's nearly singular, and near it the steps along them ran into hundreds of the
        // step box's bounds at once: at HS N = 200, 24 of the last 29 iterations went to
        // Clarabel. The proximal-point pass removes δ again where the face's curvature allows.
        let prox = prox.max(PROX_MAX);
        let w = shortcut::warm_start(
            &mut self.qp,
            &face.data(rho, prox),
            start,
            interior,
            self.set.rho_max,
        )?;
        let (rows, held) = active_face(&w, face.cl, face.cu);
        let (h_shifted, shift) =
            self.convex
                .face(exact, face.j, &rows, &held, prox, FACE_MAX_SHIFT)?;
        if shift == 0.0 {
            return Some(w);
        }
        let shifted = QpArgs {
            h: &h_shifted,
            ..*face
        };
        self.qp
            .polish(&shifted.data(rho, prox), &w)
            .filter(|w| shortcut::within(w, rho, self.set.rho_max))
    }

    /// Least-squares multipliers of the equality rows at `p` (the QP module's, on the face of
    /// the constraints and bounds within [`NEAR_BOUND`] of a bound; the other rows' are
    /// zero); `None` where one, times its row's largest scaled Jacobian entry, exceeds
    /// [`MAX_INITIAL_MULTIPLIER`], which says the constraints are nearly dependent there.
    ///
    /// (Times the row's norm, because a row's scale is arbitrary: its multiplier scales
    /// inversely with it, its contributions to the Lagrangian's gradient and Hessian, λ ∇c
    /// and λ ∇²c, not at all. A boundary row scaled by its value, the hang glider's
    /// y(0) = 1000 m on an altitude scaled by its variation, 100 m, has Jacobian entries of
    /// 0.1, and at the glider's trapezoidal N = 100 optimum the plain test saw a multiplier of
    /// 1041 for a contribution of 104, against an objective gradient of 100 (scaled). It
    /// dropped all of them, and from zero multipliers the subproblems of the solve on N = 400
    /// were linear programs whose steps ran to the step box, growing fourfold each time, until
    /// the iterates were far off (`Infeasible`, x(tf) = 9e5 m). With them it converges.)
    fn least_squares_multipliers(
        &mut self,
        p: &Point,
        (xl, xu, cl, cu): &(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>),
    ) -> Option<Vec<f64>> {
        let g = self.scaled_grad(p);
        let jv = self.scaled_jac(p);
        let lb: Vec<f64> = (0..self.n).map(|j| xl[j] - p.xs[j]).collect();
        let ub: Vec<f64> = (0..self.n).map(|j| xu[j] - p.xs[j]).collect();
        let args = QpArgs {
            h: &[],
            g: &g,
            j: &jv,
            c: &p.c,
            cl,
            cu,
            lb: &lb,
            ub: &ub,
            tol: self.set.tol,
        };
        let q = args.data(self.set.rho_init, 0.0);
        let lam = self.qp.least_squares_multipliers(&q, NEAR_BOUND)?;
        let largest = lam
            .iter()
            .zip(self.convex.row_sizes(&jv))
            .fold(0.0_f64, |a, (l, r)| a.max(l.abs() * r));
        (largest <= MAX_INITIAL_MULTIPLIER).then_some(lam)
    }

    /// `p` moved by the shortest step onto its linearised equalities and violated
    /// constraints (the QP module's `projection`, which does not use the bounds passed to
    /// it), clamped to the bounds, and evaluated with the multipliers `lam`; `None` if the
    /// step cannot be made or evaluated.
    fn projected(
        &mut self,
        p: &Point,
        lam: &[f64],
        (xl, xu, cl, cu): &(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>),
    ) -> Option<Point> {
        let jv = self.scaled_jac(p);
        let args = QpArgs {
            h: &[],
            g: &[],
            j: &jv,
            c: &p.c,
            cl,
            cu,
            lb: xl,
            ub: xu,
            tol: self.set.tol,
        };
        let d = self.qp.projection(&args.data(self.set.rho_init, 0.0))?;
        let xs = (0..self.n)
            .map(|j| (p.xs[j] + d[j]).clamp(xl[j], xu[j]))
            .collect();
        self.eval_point(xs, lam).ok()
    }

    fn new(nlp: &'a dyn Nlp, set: &'a SqpSettings) -> Self {
        let (n, m) = (nlp.n(), nlp.m());
        let (xl, xu) = nlp.variable_bounds();
        let (cl, cu) = nlp.constraint_bounds();
        let st = nlp.structure();
        let convex = convexify::Convexifier::new(n, m, &st.elements, &st.jac);
        let mut qp = ElasticQp::new(n, m, &convex.entries, &st.jac, &cl, &cu)
            .with_face_hessian(convex.face_entries());
        qp.faer = set.faer_kkt;
        let sx = nlp.variable_scale();
        let wc = nlp.constraint_scale().iter().map(|s| 1.0 / s).collect();
        Sqp {
            nlp,
            set,
            n,
            m,
            xl,
            xu,
            cl,
            cu,
            sc: Scaling { sx, wc, wf: 1.0 },
            qp,
            convex,
            start: Instant::now(),
        }
    }

    fn unscale_x(&self, xs: &[f64]) -> Vec<f64> {
        xs.iter().zip(&self.sc.sx).map(|(a, s)| a * s).collect()
    }

    /// Evaluates values only, in scaled terms.
    fn eval(&self, xs: &[f64]) -> Result<(f64, Vec<f64>), EvalError> {
        let x = self.unscale_x(xs);
        let mut c = vec![0.0; self.m];
        let f = self.nlp.eval(&x, &mut c)?;
        Ok((
            self.sc.wf * f,
            c.iter().zip(&self.sc.wc).map(|(a, w)| a * w).collect(),
        ))
    }

    /// Evaluates derivatives at scaled `xs` with scaled multipliers `lam`.
    fn eval_point(&self, xs: Vec<f64>, lam: &[f64]) -> Result<Point, EvalError> {
        let x = self.unscale_x(&xs);
        let lam_u: Vec<f64> = lam.iter().zip(&self.sc.wc).map(|(l, w)| l * w).collect();
        let mut d = Derivatives::default();
        self.nlp.eval_derivatives(&x, self.sc.wf, &lam_u, &mut d)?;
        let f = self.sc.wf * d.f;
        let c = d.c.iter().zip(&self.sc.wc).map(|(a, w)| a * w).collect();
        Ok(Point { xs, d, f, c })
    }

    /// Scaled gradient and Jacobian values of a point.
    fn scaled_grad(&self, p: &Point) -> Vec<f64> {
        p.d.grad
            .iter()
            .zip(&self.sc.sx)
            .map(|(g, s)| self.sc.wf * g * s)
            .collect()
    }
    fn scaled_jac(&self, p: &Point) -> Vec<f64> {
        let st = self.nlp.structure();
        st.jac
            .iter()
            .zip(&p.d.jac)
            .map(|(&(r, c), v)| self.sc.wc[r] * v * self.sc.sx[c])
            .collect()
    }

    fn scaled_bounds(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let xl = self
            .xl
            .iter()
            .zip(&self.sc.sx)
            .map(|(b, s)| b / s)
            .collect();
        let xu = self
            .xu
            .iter()
            .zip(&self.sc.sx)
            .map(|(b, s)| b / s)
            .collect();
        let cl = self
            .cl
            .iter()
            .zip(&self.sc.wc)
            .map(|(b, w)| b * w)
            .collect();
        let cu = self
            .cu
            .iter()
            .zip(&self.sc.wc)
            .map(|(b, w)| b * w)
            .collect();
        (xl, xu, cl, cu)
    }

    /// Gradient-based scaling at the starting point (as IPOPT does): no row of the Jacobian
    /// and no entry of the gradient exceeds `max_gradient` in the scaled problem.
    fn gradient_scaling(&mut self, x0s: &[f64]) -> Result<(), EvalError> {
        let p = self.eval_point(x0s.to_vec(), &vec![0.0; self.m])?;
        let g = self.scaled_grad(&p);
        let gmax = g.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if gmax > self.set.max_gradient {
            self.sc.wf = self.set.max_gradient / gmax;
        }
        let jv = self.scaled_jac(&p);
        let mut row_max = vec![0.0_f64; self.m];
        for (&(r, _), v) in self.nlp.structure().jac.iter().zip(&jv) {
            row_max[r] = row_max[r].max(v.abs());
        }
        for (w, rm) in self.sc.wc.iter_mut().zip(&row_max) {
            if *rm > self.set.max_gradient {
                *w *= self.set.max_gradient / rm;
            }
        }
        Ok(())
    }

    /// `J d` for the scaled Jacobian values `jv`.
    fn jac_times(&self, jv: &[f64], d: &[f64]) -> Vec<f64> {
        let mut jd = vec![0.0; self.m];
        for (&(r, c), v) in self.nlp.structure().jac.iter().zip(jv) {
            jd[r] += v * d[c];
        }
        jd
    }

    fn kkt(
        &self,
        p: &Point,
        lam: &[f64],
        z: &[f64],
        b: &(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>),
    ) -> Kkt {
        let (xl, xu, cl, cu) = b;
        let primal = (0..self.m).fold(0.0_f64, |a, i| a.max(violation(p.c[i], cl[i], cu[i])));
        let mut r = self.scaled_grad(p);
        let jv = self.scaled_jac(p);
        for (&(row, col), v) in self.nlp.structure().jac.iter().zip(&jv) {
            r[col] += v * lam[row];
        }
        for (rj, zj) in r.iter_mut().zip(z) {
            *rj += zj;
        }
        let nmult = (lam.iter().map(|v| v.abs()).sum::<f64>()
            + z.iter().map(|v| v.abs()).sum::<f64>())
            / ((self.n + self.m).max(1) as f64);
        let s_d = nmult.max(100.0) / 100.0;
        let dual = r.iter().fold(0.0_f64, |a, v| a.max(v.abs())) / s_d;
        let mut comp = 0.0_f64;
        // (Not of equalities: there λ·|c − cl| is only the violation, which `primal` measures,
        // times a multiplier that a badly scaled problem can make 1e3.)
        for i in (0..self.m).filter(|&i| cl[i] != cu[i]) {
            let (lp, lm) = (lam[i].max(0.0), (-lam[i]).max(0.0));
            if cu[i].is_finite() {
                comp = comp.max(lp * (cu[i] - p.c[i]).abs());
            }
            if cl[i].is_finite() {
                comp = comp.max(lm * (p.c[i] - cl[i]).abs());
            }
        }
        for j in 0..self.n {
            let (zp, zm) = (z[j].max(0.0), (-z[j]).max(0.0));
            if xu[j].is_finite() {
                comp = comp.max(zp * (xu[j] - p.xs[j]).abs());
            }
            if xl[j].is_finite() {
                comp = comp.max(zm * (p.xs[j] - xl[j]).abs());
            }
        }
        let x = self.unscale_x(&p.xs);
        let mut unscaled = (0..self.m).fold(0.0_f64, |a, i| {
            a.max(violation(p.c[i] / self.sc.wc[i], self.cl[i], self.cu[i]))
        });
        for ((xj, lo), hi) in x.iter().zip(&self.xl).zip(&self.xu) {
            unscaled = unscaled.max(violation(*xj, *lo, *hi));
        }
        Kkt {
            primal,
            dual,
            complementarity: comp / s_d,
            unscaled_violation: unscaled,
        }
    }

    /// Whether residuals `a` are better than `b`: less infeasible, or, both (nearly) feasible,
    /// closer to a KKT point.
    fn better(&self, a: &Kkt, b: &Kkt) -> bool {
        let feasible = self.set.acceptable_tol;
        if a.primal <= feasible && b.primal <= feasible {
            a.max() < b.max()
        } else {
            a.primal < b.primal
        }
    }

    /// The ℓ1 constraint violation the filter measures.
    fn theta(&self, c: &[f64], cl: &[f64], cu: &[f64]) -> f64 {
        (0..self.m)
            .map(|i| violation(c[i], cl[i], cu[i]))
            .sum::<f64>()
    }

    /// The constraints violated by more than the tolerance (in scaled terms, so that rounding
    /// noise is not listed), largest amount first, as the user reads them: in their own units.
    fn violations(&self, c: &[f64]) -> Vec<Violation> {
        let mut v: Vec<Violation> = (0..self.m)
            .filter_map(|i| {
                let scaled =
                    violation(c[i], self.cl[i] * self.sc.wc[i], self.cu[i] * self.sc.wc[i]);
                let amount = violation(c[i] / self.sc.wc[i], self.cl[i], self.cu[i]);
                (scaled > self.set.tol && c[i].is_finite()).then(|| Violation {
                    index: i,
                    description: self.nlp.describe_constraint(i),
                    amount,
                })
            })
            .collect();
        v.sort_by(|a, b| b.amount.total_cmp(&a.amount));
        v.truncate(10);
        v
    }

    fn run(mut self, observer: &mut dyn Observer) -> SqpResult {
        let x0 = self.nlp.initial_point();
        let mut x0s: Vec<f64> = (0..self.n)
            .map(|j| x0[j].clamp(self.xl[j], self.xu[j]) / self.sc.sx[j])
            .collect();
        let clipped = (0..self.n)
            .filter(|&j| x0[j] < self.xl[j] || x0[j] > self.xu[j])
            .count();
        if clipped > 0 {
            observer.warn(&format!(
                "{clipped} entries of the initial guess were outside their bounds and were clipped"
            ));
        }
        for v in x0s.iter_mut() {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        if let Err(e) = self.gradient_scaling(&x0s) {
            return self.fail_at_start(x0, e);
        }
        let bounds = self.scaled_bounds();
        let mut lam = vec![0.0; self.m];
        let mut z = vec![0.0; self.n];
        let mut p = match self.eval_point(x0s, &lam) {
            Ok(p) => p,
            Err(e) => return self.fail_at_start(x0, e),
        };
        if self.set.least_squares_multipliers
            && let Some(l) = self.least_squares_multipliers(&p, &bounds)
        {
            lam = l;
            p = match self.eval_point(p.xs.clone(), &lam) {
                Ok(p) => p,
                Err(e) => return self.fail_at_start(x0, e),
            };
        }
        // With initial multipliers, the penalty starts above them: the ℓ1 penalty is exact
        // only beyond the largest multiplier, and below it a subproblem at a feasible point
        // trades violation for objective, which the steering (only while the point is
        // infeasible) does not correct. The hang glider restarted from its trapezoidal
        // N = 100 optimum (largest multiplier 1041, scaled) took 305 iterations from ρ = 10,
        // its first step running to the step box; N = 400 from that optimum, 67 instead of 6.
        let lam_max = lam.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        let mut rho = self
            .set
            .rho_init
            .max((PENALTY_MARGIN * lam_max).min(self.set.rho_max));
        let mut filter = Filter::new(self.theta(&p.c, &bounds.2, &bounds.3));
        let mut delta: f64 = 0.0;
        let mut trust = self.set.initial_trust_box.min(self.set.trust_box);
        let mut history = Vec::new();
        let mut qp_total = 0usize;
        let mut status;
        let mut message = String::new();
        let mut last_alpha = 0.0;
        let mut last_dmax = 0.0;
        let mut watchdog = 0;
        // The last line search failed on the unverified exact Hessian's step.
        let mut exact_rejected = false;
        let mut last_convexity = convexify::Convexity::Clamped;
        let mut last_qp_iters = 0;
        let mut kkt;
        let mut best: Option<Best> = None;
        let mut thetas: Vec<f64> = Vec::new();
        let mut iter = 0;
        let mut shortcuts = Shortcuts::new(self.n);
        loop {
            kkt = self.kkt(&p, &lam, &z, &bounds);
            // Stationary to tolerance and all but feasible: the shortest step onto the
            // linearised constraints removes the violation to second order and moves the
            // point too little to spoil its stationarity. It ends the solve when it reaches a
            // KKT point. Goddard's singular arc needs it: there, once the face steps rounded
            // differently (polishing that gives up at its first pass), a point violated by
            // 2.5e-8 was followed by a step to 2e-11 that left a dual residual of 3e-5, and
            // 15 iterations later the solve ended Acceptable; projected, it converges at once.
            if kkt.primal > self.set.tol
                && kkt.primal <= self.set.acceptable_tol
                && kkt.dual <= self.set.tol
                && kkt.complementarity <= self.set.tol
                && let Some(np) = self.projected(&p, &lam, &bounds)
            {
                let k = self.kkt(&np, &lam, &z, &bounds);
                if k.max() <= self.set.tol {
                    (p, kkt) = (np, k);
                }
            }
            let log = IterationLog {
                iter,
                objective: p.f / self.sc.wf,
                primal: kkt.primal,
                dual: kkt.dual,
                complementarity: kkt.complementarity,
                step: last_alpha,
                penalty: rho,
                step_norm: last_dmax,
                exact_hessian: matches!(
                    last_convexity,
                    convexify::Convexity::Exact(_)
                        | convexify::Convexity::Unverified(_)
                        | convexify::Convexity::Face(_)
                ),
                trust_box: trust,
                qp_iterations: last_qp_iters,
                seconds: self.start.elapsed().as_secs_f64(),
            };
            observer.iteration(&log);
            if best.as_ref().is_none_or(|b| self.better(&kkt, &b.kkt)) {
                best = Some(Best {
                    iter,
                    xs: p.xs.clone(),
                    c: p.c.clone(),
                    f: p.d.f,
                    lam: lam.clone(),
                    z: z.clone(),
                    kkt,
                });
            }
            history.push(log);
            if kkt.max() <= self.set.tol {
                status = SqpStatus::Converged;
                break;
            }
            // No progress among feasible points (`acceptable`).
            if let Some(b) = &best
                && acceptable::stalled(
                    history.iter().map(|l| l.primal),
                    (b.iter, b.kkt.max()),
                    self.set.acceptable_tol,
                )
            {
                status = SqpStatus::Acceptable;
                message = format!(
                    "no iterate better than that of iteration {} in the last {ACCEPTABLE_ITER} iterations, all feasible within the acceptable tolerance",
                    b.iter
                );
                break;
            }
            // Stalled infeasibility: the penalty has put feasibility far above the objective,
            // and yet the violation has hardly moved over many iterations. Steps still
            // shave a little off it (the ℓ1 measure is not smooth at its minimiser), so the
            // linearised test below never fires; this one ends the solve in seconds instead
            // of at the iteration limit.
            let theta = self.theta(&p.c, &bounds.2, &bounds.3);
            thetas.push(theta);
            if iter >= STALL_WINDOW
                && rho >= 1e3 * self.set.rho_init
                && kkt.primal > STALL_VIOLATION
                && thetas[iter + 1 - STALL_WINDOW..]
                    .iter()
                    .all(|&t| t > (1.0 - STALL_REDUCTION) * thetas[iter - STALL_WINDOW])
            {
                status = SqpStatus::Infeasible;
                message = format!(
                    "the constraints' violation fell by less than {:.0} % over the last {STALL_WINDOW} iterations with the penalty at {rho:.0e}: the problem is probably (locally) infeasible; see the most violated constraints",
                    100.0 * STALL_REDUCTION
                );
                break;
            }
            if iter >= self.set.max_iter {
                // (Ends `Acceptable` below if the iterate returned is within acceptable_tol.)
                message = "iteration limit reached: try a better initial guess, a coarser mesh first, or check the scaling of the variables".into();
                status = SqpStatus::IterationLimit;
                break;
            }
            iter += 1;
            let g = self.scaled_grad(&p);
            let jv = self.scaled_jac(&p);
            let (xl, xu, cl, cu) = &bounds;
            // The augmented term weighs the equality rows (inequalities change activity
            // between iterations, and weighing them distorted the steps in tests).
            let resid: Vec<Option<f64>> = (0..self.m)
                .map(|i| (cl[i] == cu[i]).then(|| p.c[i] - cl[i]))
                .collect();
            let bound_active: Vec<bool> = (0..self.n)
                .map(|j| z[j].abs() > 1e-10 && (p.xs[j] - xl[j]).min(xu[j] - p.xs[j]) < 1e-6)
                .collect();
            let mut gq = g.clone();
            // A proximal term that vanishes with the KKT error: it fixes flat directions of
            // the model without spoiling the fast local convergence.
            // Once the point is stationary to tolerance and only feasibility is left, a firm
            // one stops the Newton steps drifting along nearly flat directions of the
            // Lagrangian (lifting's elbow), each drift making new violation through the
            // constraints' curvature: at N = 50 that drift took 40 iterations. (Not at the
            // first iterate: its zero multipliers make any unconstrained-stationary guess,
            // such as block_move's u = 0, look stationary.)
            let prox =
                if iter > 1 && kkt.dual <= self.set.tol && kkt.complementarity <= self.set.tol {
                    FEASIBILITY_PROX
                } else {
                    (1e-3 * kkt.max()).clamp(1e-10, PROX_MAX)
                };
            delta = delta.max(prox);
            let g_plain = gq.clone();
            // The unconvexified element values, for the exact mode and the face step.
            let exact = convexify::element_values(
                &self.nlp.structure().elements,
                &p.d.hess,
                &self.sc.sx,
                None,
            );
            let (mut h, mut convexity) =
                self.convex
                    .values(&exact, &jv, &resid, &bound_active, prox, &mut gq);
            let lb: Vec<f64> = (0..self.n).map(|j| (xl[j] - p.xs[j]).max(-trust)).collect();
            let ub: Vec<f64> = (0..self.n).map(|j| (xu[j] - p.xs[j]).min(trust)).collect();
            let viol0: f64 = (0..self.m).map(|i| violation(p.c[i], cl[i], cu[i])).sum();
            // A thousandth of the KKT error, within [1e-9, 1e-7]; up to 1e-4 in the first
            // iteration far from feasibility: its subproblems, linearised at the guess, only
            // point the way. (Lifting HS N = 50: 9 interior-point iterations instead of 22,
            // and 38 SQP iterations instead of 57; with the penalty's subproblems at 1e-7, 50.)
            // Not later: tolerances that loose while the violation stays large took the solve
            // from a coarse mesh's solution (lifting `-n 15,50`) to the iteration limit.
            let cap = if iter == 1 && kkt.primal > FAR_VIOLATION {
                QP_TOL_FIRST
            } else {
                QP_TOL
            };
            let qp_tol = (1e-3 * kkt.max()).clamp(1e-9, cap);
            // The trial solve of an unverified exact subproblem, reused as the first solve.
            let mut trial: Option<QpSolution> = None;
            let mut trial_polished = false;
            shortcuts.next_iteration();
            if let convexify::Convexity::Unverified(_) = convexity {
                // A step of the exact Hessian where it is positive definite on the step's
                // face: from the warm start's polishing passes when they settle on such a
                // face. Otherwise, in the local phase only (far from feasibility an
                // unverified step can lead the iterates astray before the filter has a say),
                // Clarabel's solution of the exact subproblem, unregularised. Either is kept
                // only if it descends on the merit function.
                let local_phase = kkt.primal <= 1e-4;
                let args = QpArgs {
                    h: &h,
                    g: &gq,
                    j: &jv,
                    c: &p.c,
                    cl,
                    cu,
                    lb: &lb,
                    ub: &ub,
                    tol: qp_tol,
                };
                let shifted = matches!(last_convexity, convexify::Convexity::Face(d) if d > 0.0);
                if !exact_rejected && iter > 1 && shortcuts.exact_due(shifted) {
                    // Their point is a strict local solution of the exact subproblem, at the
                    // cost of a few factorisations instead of an interior-point solve.
                    let face = QpArgs {
                        h: &self.convex.without_augmentation(&h),
                        g: &g,
                        ..args
                    };
                    trial = self.exact_warm_start(
                        &face,
                        &exact,
                        (&shortcuts.start(&lam), shortcuts.interior()),
                        (rho, prox),
                    );
                    trial_polished = trial.is_some();
                    shortcuts.exact_outcome(trial_polished);
                }
                if trial.is_none() && local_phase && !exact_rejected {
                    let data = args.data(rho, delta);
                    trial = shortcuts
                        .plain_form(&mut self.qp, &data, self.set.rho_max, &mut qp_total)
                        .or_else(|| {
                            let t = self.qp.solve(&data).ok()?;
                            qp_total += t.iterations as usize;
                            Some(t)
                        });
                }
                trial = trial.filter(|t| {
                    let gd: f64 = g.iter().zip(&t.d).map(|(a, b)| a * b).sum();
                    matches!(t.status, SolverStatus::Solved | SolverStatus::AlmostSolved)
                        && gd + rho * (t.s.iter().sum::<f64>() - viol0) < 0.0
                });
                if trial.is_none() {
                    if local_phase {
                        self.qp.reset();
                    }
                    gq = g_plain;
                    (h, convexity) = self.convex.clamped(
                        &self.nlp.structure().elements,
                        &p.d.hess,
                        &self.sc.sx,
                        self.set.min_curvature,
                    );
                }
            }
            last_convexity = convexity;
            // Solve; then steer the penalty: raise it while that makes the step remove
            // markedly more of the linearised violation (Byrd, Nocedal and Waltz's idea in a
            // cheap form), so that ρ grows only as far as feasibility needs.
            let qp_args = QpArgs {
                h: &h,
                g: &gq,
                j: &jv,
                c: &p.c,
                cl,
                cu,
                lb: &lb,
                ub: &ub,
                tol: qp_tol,
            };
            // The polishing passes' subproblem (below): on a face the augmented term is
            // constant, so the plain Hessian and gradient give the same step, better
            // conditioned, and the true multipliers.
            let h_face = self.convex.without_augmentation(&h);
            let face = QpArgs {
                h: &h_face,
                g: &g,
                ..qp_args
            };
            // The cheap ways first (`shortcut`): a warm start of the polishing passes, then
            // the subproblem without slacks.
            let cheap = shortcuts.solve(
                &mut self.qp,
                &face.data(rho, prox),
                &qp_args.data(rho, delta),
                &lam,
                (
                    trial.is_none(),
                    iter > 1 && !matches!(convexity, convexify::Convexity::Unverified(_)),
                ),
                self.set.rho_max,
                &mut qp_total,
            );
            let warm_used = matches!(cheap, Some((_, true)));
            let first = match (trial, cheap) {
                (Some(t), _) | (None, Some((t, _))) => Some(t),
                (None, None) => self.solve_qp(&qp_args, rho, &mut delta, &mut qp_total, observer),
            };
            let Some(mut s) = first else {
                // A smaller box bounds the subproblem and often makes it tractable again.
                if trust > 1e-6 * self.set.trust_box {
                    trust *= 0.1;
                    observer.warn(&format!(
                        "the QP subproblem failed; shrinking the step box to {trust:.3e}"
                    ));
                    continue;
                }
                status = SqpStatus::NumericalFailure;
                message = "the QP subproblem could not be solved even with regularisation: check the problem's scaling (Var::scale) and that the dynamics are smooth at the iterate".into();
                break;
            };
            let mut slack: f64 = s.s.iter().sum();
            shortcuts.solved(&s);
            if slack > 1e-3 * viol0 && viol0 > self.set.tol && rho < self.set.rho_max {
                // The best reduction of the linearised violation any penalty could give,
                // from the subproblem at the largest penalty.
                // (If that subproblem fails, the step is taken unsteered.)
                let sf = self.solve_qp(
                    &qp_args,
                    self.set.rho_max,
                    &mut delta,
                    &mut qp_total,
                    observer,
                );
                let best = sf
                    .as_ref()
                    .map_or(0.0, |sf| viol0 - sf.s.iter().sum::<f64>());
                while let Some(sf) = sf
                    .as_ref()
                    .filter(|_| viol0 - slack < 0.9 * best && rho < self.set.rho_max)
                {
                    rho = (rho * 10.0).min(self.set.rho_max);
                    if rho >= self.set.rho_max {
                        slack = sf.s.iter().sum();
                        s = sf.clone();
                        break;
                    }
                    match self.solve_qp(&qp_args, rho, &mut delta, &mut qp_total, observer) {
                        Some(s2) => {
                            slack = s2.s.iter().sum();
                            s = s2;
                        }
                        None => {
                            slack = sf.s.iter().sum();
                            s = sf.clone();
                            rho = self.set.rho_max;
                            break;
                        }
                    }
                }
            }
            // At the largest penalty the objective can still outweigh feasibility (a badly
            // scaled problem whose multipliers exceed any penalty): then the step of the
            // subproblem without objective, which reduces the linearised violation as far as
            // the bounds and the box allow, is taken instead, and the multipliers are kept.
            // It also tells a problem that is infeasible from one that is only expensive.
            let mut feasibility = false;
            if rho >= self.set.rho_max
                && viol0 > self.set.tol
                && viol0 - slack < 0.5 * viol0
                && let Some(sf) = self.feasibility_qp(&qp_args, delta, &mut qp_total, observer)
                && viol0 - slack < 0.1 * (viol0 - sf.s.iter().sum::<f64>())
            {
                slack = sf.s.iter().sum();
                s = sf;
                feasibility = true;
            }
            // Refine the interior-point answer on its active set (not for an unverified
            // Hessian: on a face where it is indefinite the exact KKT point is a saddle).
            let mut polished = warm_used || trial_polished;
            if !warm_used
                && !feasibility
                && !matches!(convexity, convexify::Convexity::Unverified(_))
                && let Some(ps) = self.qp.polish(&face.data(rho, prox), &s)
            {
                s = ps;
                polished = true;
            }
            // The clamped Hessian's steps converge only linearly (lifting crawls at ~1e-5 in
            // J per iteration). On the face this subproblem found, the exact Hessian gives
            // the Newton step wherever it is positive definite on that face, perhaps after
            // a small shift δ; the step is kept if it solves the exact subproblem on that
            // face: multipliers of the right signs, everything else feasible.
            if !feasibility && convexity == convexify::Convexity::Clamped {
                let (face, held) = active_face(&s, cl, cu);
                if let Some((h_face, shift)) =
                    self.convex
                        .face(&exact, &jv, &face, &held, prox, FACE_MAX_SHIFT)
                {
                    // The exact subproblem's solution near that face; failing that (the step
                    // runs into constraints off the face, or drops some on it), the minimiser
                    // on the face and on the constraints that block the way to it.
                    let args = QpArgs {
                        h: &h_face,
                        g: &g,
                        ..qp_args
                    };
                    let data = args.data(rho, prox);
                    let step = self
                        .qp
                        .polish(&data, &s)
                        .or_else(|| self.qp.blocked_face_step(&data, &s));
                    if let Some(fs) = step {
                        s = fs;
                        polished = true;
                        last_convexity = convexify::Convexity::Face(shift);
                    }
                }
            }
            let dmax = s.d.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let box_active = dmax >= 0.99 * trust;
            if kkt.primal > self.set.tol && viol0 - slack <= 1e-6 * viol0 && !box_active {
                // No linearised progress even at the largest penalty: no step can reduce the
                // violation locally.
                // (At the largest penalty the subproblem without objective was solved above.)
                let stuck = rho >= self.set.rho_max
                    || self
                        .feasibility_qp(&qp_args, delta, &mut qp_total, observer)
                        .is_none_or(|sf| {
                            let fmax = sf.d.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
                            viol0 - sf.s.iter().sum::<f64>() <= 1e-6 * viol0 && fmax < 0.99 * trust
                        });
                if stuck {
                    status = SqpStatus::Infeasible;
                    message = "the constraints' violation cannot be reduced from this point even at the largest penalty: the problem is (locally) infeasible; see the most violated constraints".into();
                    break;
                }
            }
            last_qp_iters = s.iterations as usize;
            // Backtracking line search with the filter; a second-order correction when the
            // full step is rejected for feasibility (the Maratos effect).
            let gd: f64 = g.iter().zip(&s.d).map(|(a, b)| a * b).sum();
            let mut alpha = 1.0;
            let mut accepted: Option<(Vec<f64>, f64)> = None;
            let mut tried_soc = false;
            while alpha >= self.set.min_step {
                let xt: Vec<f64> = (0..self.n)
                    .map(|j| (p.xs[j] + alpha * s.d[j]).clamp(xl[j], xu[j]))
                    .collect();
                match self.eval(&xt) {
                    Ok((ft, ct)) => {
                        let tht = self.theta(&ct, cl, cu);
                        let verdict = filter.test(viol0, p.f, gd, alpha, tht, ft, self.set.armijo);
                        if verdict != Verdict::Reject {
                            if verdict == Verdict::FilterStep {
                                filter.add(viol0, p.f);
                            }
                            accepted = Some((xt, alpha));
                            break;
                        }
                        if alpha == 1.0
                            && self.set.second_order_correction
                            && !tried_soc
                            && tht >= viol0
                        {
                            tried_soc = true;
                            if let Some((xc, thc, fc)) = self.second_order_correction(
                                (&qp_args, &face),
                                (&p, xl, xu),
                                &ct,
                                (&s, !polished),
                                (rho, prox),
                                &mut delta,
                                (&mut qp_total, &mut shortcuts),
                                observer,
                            ) {
                                let v = filter.test(viol0, p.f, gd, 1.0, thc, fc, self.set.armijo);
                                if v != Verdict::Reject {
                                    if v == Verdict::FilterStep {
                                        filter.add(viol0, p.f);
                                    }
                                    accepted = Some((xc, 1.0));
                                    break;
                                }
                            }
                        }
                    }
                    Err(e) => observer.warn(&format!("{e}; shortening the step")),
                }
                alpha *= 0.5;
            }
            // Near a feasible point the filter's tests are at the level of rounding errors:
            // a short full step that stays feasible is taken (a bounded watchdog) rather than
            // ending the solve on a line-search failure.
            let accepted = accepted.or_else(|| {
                if watchdog >= 3 || kkt.primal > self.set.tol || dmax > 1e-4 {
                    return None;
                }
                let xt: Vec<f64> = (0..self.n)
                    .map(|j| (p.xs[j] + s.d[j]).clamp(xl[j], xu[j]))
                    .collect();
                let (_, ct) = self.eval(&xt).ok()?;
                (self.theta(&ct, cl, cu) <= 10.0 * self.set.tol).then(|| {
                    watchdog += 1;
                    (xt, 1.0)
                })
            });
            if accepted.is_some() && alpha >= self.set.min_step {
                watchdog = 0;
            }
            let Some((xn, a)) = accepted else {
                // The unverified exact Hessian's step can be poor where the Hessian is
                // indefinite off the face (lifting's paper variant: its violation grew
                // quadratically along it): the convexified one gets its turn, with the box
                // as it was.
                if matches!(convexity, convexify::Convexity::Unverified(_)) && !exact_rejected {
                    exact_rejected = true;
                    observer.warn("line search failed on the exact Hessian's step; retrying with the convexified one");
                    continue;
                }
                if trust > 1e-6 * self.set.trust_box {
                    trust *= 0.1;
                    observer.warn(&format!(
                        "line search failed; shrinking the step box to {trust:.3e}"
                    ));
                    continue;
                }
                if kkt.max() <= self.set.acceptable_tol {
                    status = SqpStatus::Acceptable;
                } else if kkt.primal > self.set.tol && rho >= self.set.rho_max {
                    // Feasibility had all the weight a penalty can give and no step reduces
                    // the violation: a local minimiser of the infeasibility.
                    status = SqpStatus::Infeasible;
                    message = "no step reduces the constraints' violation even at the largest penalty: the problem is (locally) infeasible; see the most violated constraints".into();
                } else {
                    status = SqpStatus::NumericalFailure;
                    message = "the line search could not reduce the constraint violation or the objective: the problem may be badly scaled or non-smooth at the iterate; try a better initial guess or a finer mesh".into();
                }
                break;
            };
            exact_rejected = false;
            last_alpha = a;
            last_dmax = a * dmax;
            // The step box follows the steps the line search accepts: it grows after full
            // steps that reached it and shrinks to what was accepted otherwise, so that the
            // next linearisation is trusted about as far as the last one deserved.
            if a == 1.0 {
                if box_active {
                    trust = (trust * 4.0).min(self.set.trust_box).max(trust);
                }
            } else {
                trust = (a * dmax).max(0.1 * trust);
            }
            // The subproblem's multipliers are the best estimate whatever the step length:
            // blending with old ones after a short step would keep a stale Hessian.
            let (lam_before, z_before) = (lam.clone(), z.clone());
            if feasibility {
                // Those of a subproblem without objective say nothing of the Lagrangian.
                s.lambda.copy_from_slice(&lam);
                s.z.copy_from_slice(&z);
            }
            lam.copy_from_slice(&s.lambda);
            // With the augmented term the subproblem's multipliers are shifted by its
            // gradient, μ w (c + J d − target) on the weighed rows and μ d on held bounds; the
            // multipliers of the linearised constraints are the sum. Without this shift the
            // small residuals Clarabel leaves, times a large μ, show up as dual infeasibility.
            if let (false, convexify::Convexity::Exact(mu) | convexify::Convexity::Unverified(mu)) =
                (polished || feasibility, convexity)
            {
                let mut r: Vec<f64> = resid.iter().map(|v| v.unwrap_or(0.0)).collect();
                for (&(row, col), v) in self.nlp.structure().jac.iter().zip(&jv) {
                    if resid[row].is_some() {
                        r[row] += v * s.d[col];
                    }
                }
                for ((l, ri), w) in lam.iter_mut().zip(&r).zip(&self.convex.weight) {
                    *l += mu * w * ri;
                }
                for (j, &held) in bound_active.iter().enumerate() {
                    if held {
                        s.z[j] += mu * s.d[j];
                    }
                }
            }
            // A multiplier of the step box is not a bound multiplier of the NLP: keeping it
            // would cancel the dual residual and report a box-limited step as converged.
            shortcuts.taken(&s, !polished);
            for j in 0..self.n {
                let at_true_bound = if s.z[j] > 0.0 {
                    xu[j] - p.xs[j] <= trust
                } else {
                    p.xs[j] - xl[j] <= trust
                };
                z[j] = if at_true_bound { s.z[j] } else { 0.0 };
            }
            let model = (a == 1.0 && box_active).then(|| {
                // `exact` holds the values of the P pattern's leading element entries.
                let hdd = self
                    .convex
                    .entries
                    .iter()
                    .zip(&exact)
                    .map(|(&(i, j), v)| if i == j { 1.0 } else { 2.0 } * v * s.d[i] * s.d[j])
                    .sum::<f64>();
                let jd = self.jac_times(&jv, &s.d);
                let c: Vec<f64> = p.c.iter().zip(&jd).map(|(c, jd)| c + jd).collect();
                ((p.f, p.f + gd + 0.5 * hdd), (p.c.clone(), c))
            });
            match self.eval_point(xn, &lam) {
                Ok(np) => {
                    p = np;
                    // A box-limited step on which the quadratic model and the linearised
                    // constraints were exact to rounding (a linear-quadratic problem, such as
                    // block_move or bryson_denham): nothing is gained by trusting the model
                    // less than fully.
                    if let Some(((f0, f_model), (c0, c_model))) = model
                        && model_is_exact((f0, p.f, f_model), (&c0, &p.c, &c_model))
                    {
                        // (Beyond `trust_box` too: the solution of a badly scaled linear-quadratic
                        // problem can lie far outside it.)
                        trust = (10.0 * trust).max(self.set.trust_box);
                    }
                }
                // The line search saw finite values there, but not the derivatives: a shorter
                // step may stay where they are defined.
                Err(e) if trust > 1e-6 * self.set.trust_box => {
                    observer.warn(&format!("{e}; shortening the step"));
                    trust = 0.5 * a * dmax;
                    lam = lam_before;
                    z = z_before;
                }
                Err(e) => {
                    status = SqpStatus::NumericalFailure;
                    message = format!("{e}");
                    break;
                }
            }
        }
        if status != SqpStatus::Converged && status != SqpStatus::Infeasible {
            kkt = self.kkt(&p, &lam, &z, &bounds);
        }
        // A solve that failed returns its best iterate, which need not be its last.
        let mut xs = p.xs;
        let mut c = p.c;
        let mut objective = p.d.f;
        if let (
            SqpStatus::IterationLimit | SqpStatus::NumericalFailure | SqpStatus::Acceptable,
            Some(b),
        ) = (status, best)
            && self.better(&b.kkt, &kkt)
        {
            message = format!(
                "{message}; the result is the best iterate, of iteration {}",
                b.iter
            );
            (xs, c, objective, lam, z, kkt) = (b.xs, b.c, b.f, b.lam, b.z, b.kkt);
        }
        // No further progress, but what is returned meets the looser tolerance (as IPOPT's
        // "solved to acceptable level").
        if matches!(
            status,
            SqpStatus::IterationLimit | SqpStatus::NumericalFailure
        ) && kkt.max() <= self.set.acceptable_tol
        {
            message = format!(
                "{message}; the KKT residuals ({:.1e}) meet the acceptable tolerance {:.0e}",
                kkt.max(),
                self.set.acceptable_tol
            );
            status = SqpStatus::Acceptable;
        }
        let violations = if kkt.primal > self.set.tol {
            self.violations(&c)
        } else {
            Vec::new()
        };
        let x = self.unscale_x(&xs);
        let lambda = lam
            .iter()
            .zip(&self.sc.wc)
            .map(|(l, w)| l * w / self.sc.wf)
            .collect();
        let zu = z
            .iter()
            .zip(&self.sc.sx)
            .map(|(v, s)| v / s / self.sc.wf)
            .collect();
        observer.finish(status, &message);
        SqpResult {
            status,
            objective,
            x,
            lambda,
            z: zu,
            kkt,
            iterations: iter,
            qp_iterations: qp_total,
            history,
            violations,
            message,
            solve_seconds: self.start.elapsed().as_secs_f64(),
        }
    }

    /// Solves one subproblem at penalty `rho`, resetting Clarabel and regularising the
    /// Hessian when it fails; `delta` keeps the regularisation that worked, decaying.
    fn solve_qp(
        &mut self,
        a: &QpArgs,
        rho: f64,
        delta: &mut f64,
        qp_total: &mut usize,
        observer: &mut dyn Observer,
    ) -> Option<QpSolution> {
        for attempt in 0..5 {
            match self.qp.solve(&a.data(rho, *delta)) {
                Ok(s) if matches!(s.status, SolverStatus::Solved | SolverStatus::AlmostSolved) => {
                    *qp_total += s.iterations as usize;
                    *delta = if *delta < 1e-9 { 0.0 } else { *delta * 0.1 };
                    return Some(s);
                }
                Ok(s) => {
                    *qp_total += s.iterations as usize;
                    observer.warn(&format!(
                        "QP subproblem ended with {:?} (attempt {}); retrying",
                        s.status,
                        attempt + 1
                    ));
                }
                Err(e) => observer.warn(&format!("QP subproblem rejected: {e}; retrying")),
            }
            // A fresh solver with more static regularisation; at its limit, a tenfold
            // proximal term δ on H. The next call starts
            // δ a tenth below what worked: growing it by more than the decay would ratchet it
            // up over the iterations, and a δ far above the curvature of a flat direction
            // (lifting: 1e-7, where δ had reached 1e-5) stops the steps along it.
            if !self.qp.regularise_more() {
                *delta = if *delta < 1e-9 { 1e-9 } else { *delta * 10.0 };
            }
        }
        None
    }

    /// The subproblem without objective at the largest penalty: the step that reduces the
    /// linearised violation most within the bounds and the box. An LP but for a proximal
    /// term of at least 1e-6, since the objective's curvature too can outweigh the penalty.
    fn feasibility_qp(
        &mut self,
        a: &QpArgs,
        delta: f64,
        qp_total: &mut usize,
        observer: &mut dyn Observer,
    ) -> Option<QpSolution> {
        let zero_g = vec![0.0; self.n];
        let zero_h = vec![0.0; a.h.len()];
        let fa = QpArgs {
            h: &zero_h,
            g: &zero_g,
            ..*a
        };
        let mut fdelta = delta.max(1e-6);
        self.solve_qp(&fa, self.set.rho_max, &mut fdelta, qp_total, observer)
    }

    /// Re-solves the QP with the constraints shifted by their curvature along the step
    /// `step`, so that the corrected step satisfies them to second order; returns the
    /// corrected point with its violation and objective.
    ///
    /// Only the constraints' values change, so the step's active set is nearly always the
    /// correction's: polishing passes from it (on the subproblem's `face` form) solve the
    /// correction with a factorisation or two, as IPOPT's correction reuses its KKT
    /// factorisation. When they do not settle, the dual active-set method from the step's
    /// multipliers (`interior` if they are an interior-point answer's) reaches the
    /// correction's face in a few more; Clarabel solves it only when that gives up too, in
    /// the plain form where that is due (`Shortcuts::plain_form`), else the elastic one.
    #[allow(clippy::too_many_arguments)]
    fn second_order_correction(
        &mut self,
        (a, face): (&QpArgs, &QpArgs),
        (p, xl, xu): (&Point, &[f64], &[f64]),
        c_trial: &[f64],
        (step, interior): (&QpSolution, bool),
        (rho, prox): (f64, f64),
        delta: &mut f64,
        (qp_total, shortcuts): (&mut usize, &mut Shortcuts),
        observer: &mut dyn Observer,
    ) -> Option<(Vec<f64>, f64, f64)> {
        let jd = self.jac_times(a.j, &step.d);
        let c_soc: Vec<f64> = (0..self.m).map(|i| c_trial[i] - jd[i]).collect();
        let data = QpArgs { c: &c_soc, ..*face }.data(rho, prox);
        let warm = self.qp.polish(&data, step).or_else(|| {
            shortcut::warm_start(&mut self.qp, &data, step, interior, self.set.rho_max)
        });
        // The correction as Clarabel solves it: in the plain form where that is due, else with
        // slacks.
        let correction = QpArgs { c: &c_soc, ..*a };
        let s = match warm.or_else(|| {
            shortcuts.plain_form(
                &mut self.qp,
                &correction.data(rho, *delta),
                self.set.rho_max,
                qp_total,
            )
        }) {
            Some(s) => s,
            None => self.solve_qp(&correction, rho, delta, qp_total, observer)?,
        };
        let xt: Vec<f64> = (0..self.n)
            .map(|j| (p.xs[j] + s.d[j]).clamp(xl[j], xu[j]))
            .collect();
        let (ft, ct) = self.eval(&xt).ok()?;
        let th = self.theta(&ct, a.cl, a.cu);
        Some((xt, th, ft))
    }

    fn fail_at_start(&self, x0: Vec<f64>, e: EvalError) -> SqpResult {
        SqpResult {
            status: SqpStatus::NumericalFailure,
            x: x0,
            lambda: vec![0.0; self.m],
            z: vec![0.0; self.n],
            objective: f64::NAN,
            kkt: Kkt {
                primal: f64::NAN,
                dual: f64::NAN,
                complementarity: f64::NAN,
                unscaled_violation: f64::NAN,
            },
            iterations: 0,
            qp_iterations: 0,
            history: Vec::new(),
            violations: Vec::new(),
            message: format!("evaluation failed at the initial guess: {e}"),
            solve_seconds: self.start.elapsed().as_secs_f64(),
        }
    }
}
