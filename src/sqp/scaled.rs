//! The NLP in the solver's scaled terms: `x = sx ∘ x̃`, `c̃ = wc ∘ c`, `f̃ = wf f`, with the
//! evaluations, the KKT residuals and the violation measures the stages share.

use super::{Kkt, Sqp, Violation};
use crate::nlp::{Derivatives, EvalError};

/// Scaling of the NLP: `x = sx ∘ x̃`, `c̃ = wc ∘ c`, `f̃ = wf f`.
pub(super) struct Scaling {
    pub sx: Vec<f64>,
    pub wc: Vec<f64>,
    pub wf: f64,
}

/// The state of an iterate in scaled quantities.
pub(super) struct Point {
    pub xs: Vec<f64>,
    pub d: Derivatives,
    pub f: f64,
    pub c: Vec<f64>,
}

/// The scaled bounds of the variables and the constraints.
pub(super) struct Bounds {
    pub xl: Vec<f64>,
    pub xu: Vec<f64>,
    pub cl: Vec<f64>,
    pub cu: Vec<f64>,
}

pub(super) fn violation(c: f64, lo: f64, hi: f64) -> f64 {
    (lo - c).max(c - hi).max(0.0)
}

impl Sqp<'_> {
    pub(super) fn unscale_x(&self, xs: &[f64]) -> Vec<f64> {
        xs.iter().zip(&self.sc.sx).map(|(a, s)| a * s).collect()
    }

    /// Evaluates values only, in scaled terms.
    pub(super) fn eval(&self, xs: &[f64]) -> Result<(f64, Vec<f64>), EvalError> {
        let x = self.unscale_x(xs);
        let mut c = vec![0.0; self.m];
        let f = self.nlp.eval(&x, &mut c)?;
        Ok((
            self.sc.wf * f,
            c.iter().zip(&self.sc.wc).map(|(a, w)| a * w).collect(),
        ))
    }

    /// Evaluates derivatives at scaled `xs` with scaled multipliers `lam`.
    pub(super) fn eval_point(&self, xs: Vec<f64>, lam: &[f64]) -> Result<Point, EvalError> {
        let x = self.unscale_x(&xs);
        let lam_u: Vec<f64> = lam.iter().zip(&self.sc.wc).map(|(l, w)| l * w).collect();
        let mut d = Derivatives::default();
        self.nlp.eval_derivatives(&x, self.sc.wf, &lam_u, &mut d)?;
        let f = self.sc.wf * d.f;
        let c = d.c.iter().zip(&self.sc.wc).map(|(a, w)| a * w).collect();
        Ok(Point { xs, d, f, c })
    }

    /// Scaled gradient and Jacobian values of a point.
    pub(super) fn scaled_grad(&self, p: &Point) -> Vec<f64> {
        p.d.grad
            .iter()
            .zip(&self.sc.sx)
            .map(|(g, s)| self.sc.wf * g * s)
            .collect()
    }
    pub(super) fn scaled_jac(&self, p: &Point) -> Vec<f64> {
        let st = self.nlp.structure();
        st.jac
            .iter()
            .zip(&p.d.jac)
            .map(|(&(r, c), v)| self.sc.wc[r] * v * self.sc.sx[c])
            .collect()
    }

    pub(super) fn scaled_bounds(&self) -> Bounds {
        let div = |b: &[f64], s: &[f64]| b.iter().zip(s).map(|(b, s)| b / s).collect();
        let mul = |b: &[f64], w: &[f64]| b.iter().zip(w).map(|(b, w)| b * w).collect();
        Bounds {
            xl: div(&self.xl, &self.sc.sx),
            xu: div(&self.xu, &self.sc.sx),
            cl: mul(&self.cl, &self.sc.wc),
            cu: mul(&self.cu, &self.sc.wc),
        }
    }

    /// Gradient-based scaling at the starting point (as IPOPT does): no row of the Jacobian
    /// and no entry of the gradient exceeds `max_gradient` in the scaled problem.
    pub(super) fn gradient_scaling(&mut self, x0s: &[f64]) -> Result<(), EvalError> {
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
    pub(super) fn jac_times(&self, jv: &[f64], d: &[f64]) -> Vec<f64> {
        let mut jd = vec![0.0; self.m];
        for (&(r, c), v) in self.nlp.structure().jac.iter().zip(jv) {
            jd[r] += v * d[c];
        }
        jd
    }

    /// The scaled KKT residuals of `p` with multipliers `lam` and `z`, and its unscaled
    /// violation.
    pub(super) fn kkt(&self, p: &Point, lam: &[f64], z: &[f64], b: &Bounds) -> Kkt {
        let primal = (0..self.m).fold(0.0_f64, |a, i| a.max(violation(p.c[i], b.cl[i], b.cu[i])));
        let mut r = self.scaled_grad(p);
        let jv = self.scaled_jac(p);
        for (&(row, col), v) in self.nlp.structure().jac.iter().zip(&jv) {
            r[col] += v * lam[row];
        }
        for (rj, zj) in r.iter_mut().zip(z) {
            *rj += zj;
        }
        // IPOPT's s_d: the dual residuals are relative to the multipliers' mean size once it
        // exceeds a hundred (Wächter and Biegler 2006, eq. 5).
        let nmult = (lam.iter().map(|v| v.abs()).sum::<f64>()
            + z.iter().map(|v| v.abs()).sum::<f64>())
            / ((self.n + self.m).max(1) as f64);
        let s_d = nmult.max(100.0) / 100.0;
        let dual = r.iter().fold(0.0_f64, |a, v| a.max(v.abs())) / s_d;
        Kkt {
            primal,
            dual,
            complementarity: self.complementarity(p, lam, z, b) / s_d,
            unscaled_violation: self.unscaled_violation(p),
        }
    }

    /// The largest product of a multiplier and its side's distance (not of equalities: there
    /// λ·|c − cl| is only the violation, which `primal` measures, times a multiplier that a
    /// badly scaled problem can make 1e3).
    fn complementarity(&self, p: &Point, lam: &[f64], z: &[f64], b: &Bounds) -> f64 {
        let mut comp = 0.0_f64;
        for i in (0..self.m).filter(|&i| b.cl[i] != b.cu[i]) {
            let (lp, lm) = (lam[i].max(0.0), (-lam[i]).max(0.0));
            if b.cu[i].is_finite() {
                comp = comp.max(lp * (b.cu[i] - p.c[i]).abs());
            }
            if b.cl[i].is_finite() {
                comp = comp.max(lm * (p.c[i] - b.cl[i]).abs());
            }
        }
        for (j, &zj) in z.iter().enumerate() {
            let (zp, zm) = (zj.max(0.0), (-zj).max(0.0));
            if b.xu[j].is_finite() {
                comp = comp.max(zp * (b.xu[j] - p.xs[j]).abs());
            }
            if b.xl[j].is_finite() {
                comp = comp.max(zm * (p.xs[j] - b.xl[j]).abs());
            }
        }
        comp
    }

    /// The largest violation of a constraint or bound, in the problem's own units.
    fn unscaled_violation(&self, p: &Point) -> f64 {
        let x = self.unscale_x(&p.xs);
        let mut unscaled = (0..self.m).fold(0.0_f64, |a, i| {
            a.max(violation(p.c[i] / self.sc.wc[i], self.cl[i], self.cu[i]))
        });
        for ((xj, lo), hi) in x.iter().zip(&self.xl).zip(&self.xu) {
            unscaled = unscaled.max(violation(*xj, *lo, *hi));
        }
        unscaled
    }

    /// Whether residuals `a` are better than `b`: less infeasible, or, both (nearly) feasible,
    /// closer to a KKT point.
    pub(super) fn better(&self, a: &Kkt, b: &Kkt) -> bool {
        let feasible = self.set.acceptable_tol;
        if a.primal <= feasible && b.primal <= feasible {
            a.max() < b.max()
        } else {
            a.primal < b.primal
        }
    }

    /// The ℓ1 constraint violation the filter measures.
    pub(super) fn theta(&self, c: &[f64], cl: &[f64], cu: &[f64]) -> f64 {
        (0..self.m)
            .map(|i| violation(c[i], cl[i], cu[i]))
            .sum::<f64>()
    }

    /// The constraints violated by more than the tolerance (in scaled terms, so that rounding
    /// noise is not listed), largest amount first, as the user reads them: in their own units.
    pub(super) fn violations(&self, c: &[f64]) -> Vec<Violation> {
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
}
