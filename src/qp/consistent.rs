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

use super::{
    Pattern, QpData, QpError, QpSolution, Rows, push_bound_entries, push_bound_values, rejected,
    set_bound_rhs,
};
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};

pub(super) struct ConsistentQp {
    n: usize,
    p_pat: Pattern,
    a_pat: Pattern,
    j_rows: Vec<usize>,
    rows: Rows,
    m_eq: usize,
    m_a: usize,
    solver: Option<DefaultSolver<f64>>,
    pvals: Vec<f64>,
    avals: Vec<f64>,
}

impl ConsistentQp {
    pub(super) fn new(
        n: usize,
        hess: &[(usize, usize)],
        jac: &[(usize, usize)],
        cl: &[f64],
        cu: &[f64],
    ) -> Self {
        let mut p_entries = hess.to_vec();
        p_entries.extend((0..n).map(|i| (i, i)));
        let mut row = 0;
        let (rows, m_eq) = Rows::new(cl, cu, true, &mut row);
        let bound_row0 = row;
        let m_a = bound_row0 + 2 * n;
        let mut a_entries = Vec::new();
        rows.jac_entries(jac, &mut a_entries);
        push_bound_entries(n, bound_row0, &mut a_entries);
        ConsistentQp {
            n,
            p_pat: Pattern::new(n, n, &p_entries),
            a_pat: Pattern::new(m_a, n, &a_entries),
            j_rows: jac.iter().map(|e| e.0).collect(),
            rows,
            m_eq,
            m_a,
            solver: None,
            pvals: Vec::new(),
            avals: Vec::new(),
        }
    }

    pub(super) fn reset(&mut self) {
        self.solver = None;
    }

    /// Clarabel's answer, whatever its status (an infeasible subproblem is the caller's
    /// signal to use the elastic form); an error if Clarabel refuses the data.
    pub(super) fn solve(
        &mut self,
        q: &QpData,
        settings: DefaultSettings<f64>,
    ) -> Result<QpSolution, QpError> {
        let n = self.n;
        let mut pv: Vec<f64> = q.h.to_vec();
        pv.extend(std::iter::repeat_n(q.delta, n));
        let mut pvals = std::mem::take(&mut self.pvals);
        self.p_pat.gather(&pv, &mut pvals);
        let mut av = Vec::with_capacity(self.a_pat.position.len());
        self.rows.jac_values(&self.j_rows, q.j, &mut av);
        push_bound_values(n, &mut av);
        let mut avals = std::mem::take(&mut self.avals);
        self.a_pat.gather(&av, &mut avals);
        let mut b = vec![0.0; self.m_a];
        self.rows.rhs(q, &mut b);
        let bound0 = self.m_a - 2 * n;
        set_bound_rhs(q, &mut b[bound0..]);
        if let Some(s) = self.solver.as_mut() {
            s.update_settings(settings).map_err(rejected)?;
            s.update_P(&pvals).map_err(rejected)?;
            s.update_A(&avals).map_err(rejected)?;
            s.update_q(&q.g.to_vec()).map_err(rejected)?;
            s.update_b(&b).map_err(rejected)?;
        } else {
            let p = self.p_pat.matrix(pvals.clone());
            let a = self.a_pat.matrix(avals.clone());
            let mut cones = vec![SupportedConeT::NonnegativeConeT(self.m_a - self.m_eq)];
            if self.m_eq > 0 {
                cones.insert(0, SupportedConeT::ZeroConeT(self.m_eq));
            }
            self.solver =
                Some(DefaultSolver::new(&p, q.g, &a, &b, &cones, settings).map_err(rejected)?);
        }
        self.pvals = pvals;
        self.avals = avals;
        let solver = self.solver.as_mut().expect("set up above");
        solver.solve();
        let sol = &solver.solution;
        let z = &sol.z;
        let lambda = self.rows.multipliers(z);
        let zb = (0..n)
            .map(|j| z[bound0 + 2 * j] - z[bound0 + 2 * j + 1])
            .collect();
        Ok(QpSolution {
            d: sol.x.clone(),
            s: vec![0.0; lambda.len()],
            lambda,
            z: zb,
            iterations: sol.iterations,
            status: sol.status.into(),
        })
    }
}
