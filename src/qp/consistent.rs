//! The subproblem without slacks, for linearisations that are consistent:
//!
//! ```text
//! minimise    ½ dᵀ H d + gᵀ d
//! subject to  c + J d = cl          (equality rows, Clarabel's zero cone)
//!             cl ≤ c + J d ≤ cu     (inequality rows)
//!             lb ≤ d ≤ ub
//! ```
//!
//! Near a solution the elastic form's slacks are zero anyway, but they cost the interior
//! point method dearly: every equality becomes two opposite inequalities (whose
//! complementarity it must drive to zero from both sides) plus a slack column, about three
//! times the rows of this form. And the elastic step is the SQP step only while ρ exceeds the
//! multipliers, which a badly scaled problem can put beyond any penalty; here the multipliers
//! are whatever they are. When the linearisation is inconsistent (far from feasibility, or
//! cut off by the step box) Clarabel reports it infeasible and the caller falls back to the
//! elastic form.

use super::{Pattern, QpData, QpSolution, push_bound_values, set_bound_rhs};
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};

pub(super) struct ConsistentQp {
    n: usize,
    m: usize,
    p_pat: Pattern,
    a_pat: Pattern,
    j_rows: Vec<usize>,
    /// Row in A of each constraint: its equality row, or its upper and lower sides if finite.
    eq_row: Vec<Option<usize>>,
    up_row: Vec<Option<usize>>,
    lo_row: Vec<Option<usize>>,
    m_eq: usize,
    m_a: usize,
    solver: Option<DefaultSolver<f64>>,
}

impl ConsistentQp {
    pub(super) fn new(
        n: usize,
        hess: &[(usize, usize)],
        jac: &[(usize, usize)],
        cl: &[f64],
        cu: &[f64],
    ) -> Self {
        let m = cl.len();
        let mut p_entries = hess.to_vec();
        p_entries.extend((0..n).map(|i| (i, i)));
        let p_pat = Pattern::new(n, n, &p_entries);
        let mut eq_row = vec![None; m];
        let mut up_row = vec![None; m];
        let mut lo_row = vec![None; m];
        let mut row = 0;
        for i in 0..m {
            if cl[i] == cu[i] {
                eq_row[i] = Some(row);
                row += 1;
            }
        }
        let m_eq = row;
        for i in 0..m {
            if cl[i] != cu[i] {
                if cu[i].is_finite() {
                    up_row[i] = Some(row);
                    row += 1;
                }
                if cl[i].is_finite() {
                    lo_row[i] = Some(row);
                    row += 1;
                }
            }
        }
        let bound_row0 = row;
        let m_a = bound_row0 + 2 * n;
        let mut a_entries = Vec::new();
        for &(r, c) in jac {
            for rr in [eq_row[r], up_row[r], lo_row[r]].into_iter().flatten() {
                a_entries.push((rr, c));
            }
        }
        for j in 0..n {
            a_entries.push((bound_row0 + 2 * j, j));
            a_entries.push((bound_row0 + 2 * j + 1, j));
        }
        ConsistentQp {
            n,
            m,
            p_pat,
            a_pat: Pattern::new(m_a, n, &a_entries),
            j_rows: jac.iter().map(|e| e.0).collect(),
            eq_row,
            up_row,
            lo_row,
            m_eq,
            m_a,
            solver: None,
        }
    }

    pub(super) fn reset(&mut self) {
        self.solver = None;
    }

    /// Clarabel's answer, whatever its status (an infeasible subproblem is the caller's
    /// signal to use the elastic form); `None` if Clarabel refuses the data.
    pub(super) fn solve(
        &mut self,
        q: &QpData,
        settings: DefaultSettings<f64>,
    ) -> Option<QpSolution> {
        let (n, m) = (self.n, self.m);
        let mut pv: Vec<f64> = q.h.to_vec();
        pv.extend(std::iter::repeat_n(q.delta, n));
        let mut pvals = Vec::new();
        self.p_pat.gather(&pv, &mut pvals);
        let mut av = Vec::with_capacity(self.a_pat.position.len());
        for (k, &v) in q.j.iter().enumerate() {
            let r = self.j_rows[k];
            if self.eq_row[r].is_some() {
                av.push(v);
            }
            if self.up_row[r].is_some() {
                av.push(v);
            }
            if self.lo_row[r].is_some() {
                av.push(-v);
            }
        }
        push_bound_values(n, &mut av);
        let mut avals = Vec::new();
        self.a_pat.gather(&av, &mut avals);
        let mut b = vec![0.0; self.m_a];
        for i in 0..m {
            if let Some(e) = self.eq_row[i] {
                b[e] = q.cl[i] - q.c[i];
            }
            if let Some(u) = self.up_row[i] {
                b[u] = q.cu[i] - q.c[i];
            }
            if let Some(l) = self.lo_row[i] {
                b[l] = q.c[i] - q.cl[i];
            }
        }
        let bound0 = self.m_a - 2 * n;
        set_bound_rhs(q, &mut b[bound0..]);
        if let Some(s) = self.solver.as_mut() {
            let updated = s.update_settings(settings).is_ok()
                && s.update_P(&pvals).is_ok()
                && s.update_A(&avals).is_ok()
                && s.update_q(&q.g.to_vec()).is_ok()
                && s.update_b(&b).is_ok();
            if !updated {
                return None;
            }
        } else {
            let p = self.p_pat.matrix(pvals);
            let a = self.a_pat.matrix(avals);
            let mut cones = vec![SupportedConeT::NonnegativeConeT(self.m_a - self.m_eq)];
            if self.m_eq > 0 {
                cones.insert(0, SupportedConeT::ZeroConeT(self.m_eq));
            }
            self.solver = Some(DefaultSolver::new(&p, q.g, &a, &b, &cones, settings).ok()?);
        }
        let solver = self.solver.as_mut().expect("set up above");
        solver.solve();
        let sol = &solver.solution;
        let z = &sol.z;
        let lambda = (0..m)
            .map(|i| {
                self.eq_row[i].map_or(0.0, |r| z[r]) + self.up_row[i].map_or(0.0, |r| z[r])
                    - self.lo_row[i].map_or(0.0, |r| z[r])
            })
            .collect();
        let zb = (0..n)
            .map(|j| z[bound0 + 2 * j] - z[bound0 + 2 * j + 1])
            .collect();
        Some(QpSolution {
            d: sol.x.clone(),
            s: vec![0.0; m],
            lambda,
            z: zb,
            iterations: sol.iterations,
            status: sol.status,
        })
    }
}
