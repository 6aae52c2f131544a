//! The blocked face step: from a KKT point of the clamped subproblem, the minimiser of
//! another Hessian's subproblem on that face and on the constraints that block the way.

use super::face::{Active, FEAS_TOL, Side};
use super::{ElasticQp, FaceError, QpData, QpSolution, QpStatus};

/// Blocking constraints a face step may add.
const MAX_BLOCKS: usize = 20;

impl ElasticQp {
    /// From `sol`, a KKT point of another subproblem with the same constraints (the clamped
    /// one), the minimiser of `q` on `sol`'s face and on the constraints that block the way
    /// to it: a primal active-set method that adds each blocking constraint (by the ratio
    /// test) and never drops one, for at most `MAX_BLOCKS` of them. `q`'s Hessian must be
    /// positive definite on the face, hence on every smaller one, so that its model falls
    /// along every segment. The multipliers are those of the last face (interpolated when its
    /// minimiser was not reached), inequalities' of the wrong sign set to zero.
    pub fn blocked_face_step(
        &mut self,
        q: &QpData,
        sol: &QpSolution,
    ) -> Result<QpSolution, FaceError> {
        self.new_face_generation();
        if sol.s.iter().any(|&s| s > FEAS_TOL) {
            return Err(FaceError::Slacks);
        }
        let (n, m) = (self.n, self.m);
        let mut active = self.predicted_active(q, &sol.d, &sol.lambda, &sol.z);
        let face_len = active.len();
        let (mut d, mut lambda, mut z) = (sol.d.clone(), sol.lambda.clone(), sol.z.clone());
        let mut on_face = vec![false; m + n];
        active.iter().for_each(|a| on_face[a.index] = true);
        loop {
            let (df, lf, zf) = self.solve_face(q, &active)?;
            let (c0, c1) = (self.linearised(q, &d), self.linearised(q, &df));
            // The first constraint off the face that the segment d → df crosses.
            let mut first: Option<(f64, Active)> = None;
            let mut test = |index: usize, v0: f64, v1: f64, lo: f64, hi: f64| {
                let hit = if v1 > hi && v0 <= hi {
                    Some(((hi - v0) / (v1 - v0), hi, Side::Upper))
                } else if v1 < lo && v0 >= lo {
                    Some(((lo - v0) / (v1 - v0), lo, Side::Lower))
                } else {
                    None
                };
                if let Some((t, target, side)) = hit
                    && first.is_none_or(|(t0, _)| t < t0)
                {
                    first = Some((
                        t,
                        Active {
                            index,
                            target,
                            side,
                        },
                    ));
                }
            };
            for i in (0..m).filter(|&i| !on_face[i]) {
                test(i, c0[i], c1[i], q.cl[i], q.cu[i]);
            }
            for j in (0..n).filter(|&j| !on_face[m + j]) {
                test(m + j, d[j], df[j], q.lb[j], q.ub[j]);
            }
            let t = first.map_or(1.0, |f| f.0);
            let lerp = |a: &mut Vec<f64>, b: &[f64]| {
                a.iter_mut().zip(b).for_each(|(x, y)| *x += t * (y - *x));
            };
            lerp(&mut d, &df);
            lerp(&mut lambda, &lf);
            lerp(&mut z, &zf);
            match first {
                Some((_, block)) if active.len() - face_len < MAX_BLOCKS => {
                    on_face[block.index] = true;
                    active.push(block);
                }
                _ => break,
            }
        }
        for a in &active {
            let y = if a.index < m {
                &mut lambda[a.index]
            } else {
                &mut z[a.index - m]
            };
            match a.side {
                Side::Upper => *y = y.max(0.0),
                Side::Lower => *y = y.min(0.0),
                Side::Equal => {}
            }
        }
        Ok(QpSolution {
            d: (0..n).map(|j| d[j].clamp(q.lb[j], q.ub[j])).collect(),
            s: vec![0.0; m],
            lambda,
            z,
            iterations: sol.iterations,
            status: QpStatus::Solved,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::face::test_data as data;

    #[test]
    fn a_blocked_face_step_adds_each_blocking_constraint() {
        // min ½|d − (2, 2)|²  s.t.  d0 + d1 ≤ 2.5,  d0 ≤ 1, from d = 0 on an empty face: the
        // bound blocks at (1, 1), the row at (1, 1.5), which is the solution, with the
        // multipliers of the row and the bound both 0.5.
        let mut qp = ElasticQp::new(
            2,
            1,
            &[(0, 0), (1, 1)],
            &[(0, 0), (0, 1)],
            &[f64::NEG_INFINITY],
            &[2.5],
        );
        let q = data(
            &[1.0, 1.0],
            &[-2.0, -2.0],
            &[1.0, 1.0],
            &[0.0],
            &[f64::NEG_INFINITY],
            &[2.5],
            &[-10.0, -10.0],
            &[1.0, 10.0],
        );
        let start = QpSolution {
            d: vec![0.0, 0.0],
            s: vec![0.0],
            lambda: vec![0.0],
            z: vec![0.0, 0.0],
            iterations: 1,
            status: QpStatus::Solved,
        };
        let p = qp.blocked_face_step(&q, &start).expect("a step");
        assert!(
            (p.d[0] - 1.0).abs() < 1e-12 && (p.d[1] - 1.5).abs() < 1e-12,
            "{:?}",
            p.d
        );
        assert!((p.lambda[0] - 0.5).abs() < 1e-10, "{:?}", p.lambda);
        assert!((p.z[0] - 0.5).abs() < 1e-10 && p.z[1] == 0.0, "{:?}", p.z);
    }
}
