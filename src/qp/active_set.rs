//! A warm-started dual active-set method (Goldfarb and Idnani 1983) on the polishing passes'
//! face systems.
//!
//! Neighbouring SQP iterates mostly share their active set: a collocation problem's
//! subproblems hold a few inequalities and a few dozen bounds active beside the equalities
//! (the collocation defects), and successive ones
//! differ by a handful. From the last subproblem's face, the method drops the constraints
//! whose multipliers have the wrong sign, then adds the most violated constraint, and with
//! it every violated bound (the step box's bounds are reached or left by the dozen). Each
//! addition moves along the segment from the current point to the minimiser of the face
//! with the constraints added, and stops where an active inequality's multiplier reaches
//! zero, to drop it; an added constraint whose multiplier has the wrong sign there leaves
//! again at once. Faces that differ from the last by a few constraints are solved with the
//! factors of a base and a bordered Schur complement (`FaceKkt`), so the few changes cost a
//! few sparse triangular solves each instead of an interior-point solve. The steps solve the
//! faces with δ as it is; the last face is solved again with the proximal-point pass, taken
//! however large it is, and kept where the answer is still a KKT point.
//!
//! The subproblem is strictly convex on the faces the method visits when its Hessian is
//! positive definite on the equalities' null space; then the answer is the one Clarabel
//! and polishing would have found, so the SQP takes the same path either way. The
//! method checks what it can (an added constraint's multiplier must take the sign that
//! removes its violation) and gives up when that fails, when a face is singular or when the
//! steps run out. Its answer is kept only if it is a KKT point of the whole subproblem.

use super::face::{Active, Iterate, Side, feas_tol, oriented, sign_tol};
use super::{ElasticQp, FaceError, QpData, QpSolution, QpStatus};

/// Most face solves of one warm start (each one a bordered solve, mostly).
const MAX_STEPS: usize = 60;

/// The method's face: its active constraints (sorted by index), which indices are on it,
/// and the face solves made.
struct Face {
    active: Vec<Active>,
    on_face: Vec<bool>,
    steps: usize,
}

impl Face {
    /// Counts a face solve; an error once they run out.
    fn step(&mut self) -> Result<(), FaceError> {
        self.steps += 1;
        if self.steps > MAX_STEPS {
            return Err(FaceError::Steps);
        }
        Ok(())
    }
}

/// From an interior-point answer, inequalities and bounds start on the face when their
/// multipliers exceed this fraction of the largest. Such an answer leaves every multiplier
/// nonzero (tens of thousands of inequalities and bounds, most of them five orders below
/// the active ones), and a start face holding them all is singular.
const START_FRACTION: f64 = 1e-6;

/// The side of `lo ≤ v ≤ hi` that holds with multiplier `y` (positive on the upper side) above
/// `floor` in magnitude, equalities always.
fn held(y: f64, floor: f64, lo: f64, hi: f64) -> Option<(Side, f64)> {
    if lo == hi {
        Some((Side::Equal, lo))
    } else if y > floor && hi.is_finite() {
        Some((Side::Upper, hi))
    } else if y < -floor && lo.is_finite() {
        Some((Side::Lower, lo))
    } else {
        None
    }
}

/// How far `v` lies outside `[lo, hi]`, and the side it crossed; `None` within tolerance.
fn violated(v: f64, lo: f64, hi: f64) -> Option<(f64, Side, f64)> {
    if v > hi + feas_tol(hi) {
        Some((v - hi, Side::Upper, hi))
    } else if v < lo - feas_tol(lo) {
        Some((lo - v, Side::Lower, lo))
    } else {
        None
    }
}

impl ElasticQp {
    /// The solution of `q` (without slacks) by the dual active-set method, started on the
    /// face that `start`'s multipliers hold active (those above `START_FRACTION` of the
    /// largest when they are an `interior`-point answer's); an error if it gives up.
    pub fn dual_active_set(
        &mut self,
        q: &QpData,
        start: &QpSolution,
        interior: bool,
    ) -> Result<QpSolution, FaceError> {
        self.new_face_generation();
        let (n, m) = (self.n, self.m);
        let floor = if interior {
            let largest = (0..m)
                .filter(|&i| q.cl[i] != q.cu[i])
                .map(|i| start.lambda[i])
                .chain(start.z.iter().copied())
                .fold(0.0_f64, |a, y| a.max(y.abs()));
            START_FRACTION * largest
        } else {
            0.0
        };
        let rows = (0..m).filter_map(|i| {
            held(start.lambda[i], floor, q.cl[i], q.cu[i]).map(|(side, target)| Active {
                index: i,
                target,
                side,
            })
        });
        let bounds = (0..n).filter_map(|j| {
            held(start.z[j], floor, q.lb[j], q.ub[j]).map(|(side, target)| Active {
                index: m + j,
                target,
                side,
            })
        });
        let mut face = Face {
            active: rows.chain(bounds).collect(),
            on_face: vec![false; m + n],
            steps: 1,
        };
        let mut x = self.face_solution(q, &face.active, false)?;
        // Dual feasibility first: drop every inequality held with the wrong sign.
        loop {
            let before = face.active.len();
            let tol = sign_tol(&x.1, &x.2);
            face.active.retain(|a| oriented(a, m, &x.1, &x.2) >= -tol);
            if face.active.len() == before {
                break;
            }
            face.step()?;
            x = self.face_solution(q, &face.active, false)?;
        }
        face.active
            .iter()
            .for_each(|a| face.on_face[a.index] = true);
        loop {
            let adding = self.violated_set(q, &x.0, &face.on_face);
            if adding.is_empty() {
                return self.settled(q, &face.active, x);
            }
            x = self.add(q, &mut face, adding, x)?;
        }
    }

    /// The answer on the face the method settled on, with `x` its solution: the same face
    /// with the proximal-point pass however large it is, where that is still a KKT point,
    /// else `x`. Along the flat directions of an optimum, where δ holds the steps to a
    /// fraction of the Newton step, the pass lengthens them, and the KKT test keeps them only
    /// where they stay within the subproblem's constraints.
    fn settled(
        &mut self,
        q: &QpData,
        active: &[Active],
        x: Iterate,
    ) -> Result<QpSolution, FaceError> {
        let (n, m) = (self.n, self.m);
        let y = self.with_proximal_pass(q, active, &x)?;
        [y, x]
            .into_iter()
            .find_map(|(d, lambda, z)| {
                self.is_kkt_point(q, active, &d, &lambda, &z)
                    .then(|| QpSolution {
                        d: (0..n).map(|j| d[j].clamp(q.lb[j], q.ub[j])).collect(),
                        s: vec![0.0; m],
                        lambda,
                        z,
                        iterations: 0,
                        status: QpStatus::Solved,
                    })
            })
            .ok_or(FaceError::NotKkt)
    }

    /// Adds `adding` to the face and moves from `x` towards the face's minimiser, dropping
    /// the inequalities whose multipliers reach zero on the way, until it is reached; returns
    /// the point reached.
    fn add(
        &mut self,
        q: &QpData,
        face: &mut Face,
        adding: Vec<Active>,
        mut x: Iterate,
    ) -> Result<Iterate, FaceError> {
        let (n, m) = (self.n, self.m);
        let active = &mut face.active;
        let mut adding_on = vec![false; m + n];
        for &p in &adding {
            let at = active.partition_point(|a| a.index < p.index);
            active.insert(at, p);
            face.on_face[p.index] = true;
            adding_on[p.index] = true;
        }
        let mut left = adding.len();
        loop {
            face.steps += 1;
            if face.steps > MAX_STEPS {
                return Err(FaceError::Steps);
            }
            let x1 = self.face_solution(q, &face.active, false)?;
            let tol = sign_tol(&x1.1, &x1.2);
            // An added constraint whose multiplier takes the wrong sign does not remove its
            // violation on this face: it leaves again at once.
            let before = face.active.len();
            let on_face = &mut face.on_face;
            face.active.retain(|a| {
                let keep = !adding_on[a.index] || oriented(a, m, &x1.1, &x1.2) > tol;
                if !keep {
                    on_face[a.index] = false;
                    adding_on[a.index] = false;
                }
                keep
            });
            if face.active.len() < before {
                left -= before - face.active.len();
                if left == 0 {
                    return Err(FaceError::WrongSign);
                }
                continue;
            }
            let mut block: Option<(f64, usize)> = None;
            for (k, a) in face.active.iter().enumerate() {
                let (u0, u1) = (oriented(a, m, &x.1, &x.2), oriented(a, m, &x1.1, &x1.2));
                if !adding_on[a.index] && u1 < -tol {
                    let t = (u0 / (u0 - u1)).max(0.0);
                    if block.is_none_or(|(t0, _)| t < t0) {
                        block = Some((t, k));
                    }
                }
            }
            let Some((t, k)) = block else {
                return Ok(x1);
            };
            lerp(&mut x, &x1, t);
            let a = face.active.remove(k);
            face.on_face[a.index] = false;
            if a.index < m {
                x.1[a.index] = 0.0;
            } else {
                x.2[a.index - m] = 0.0;
            }
        }
    }

    /// What the next step adds to the face: the constraint or bound off it that `d`
    /// violates most, on the side it crosses (first), and every other violated bound (the
    /// step box's bounds are reached or left by the dozen).
    fn violated_set(&self, q: &QpData, d: &[f64], on_face: &[bool]) -> Vec<Active> {
        let (n, m) = (self.n, self.m);
        let cd = self.linearised(q, d);
        let rows = (0..m).filter_map(|i| violated(cd[i], q.cl[i], q.cu[i]).map(|v| (i, v)));
        let bounds = (0..n).filter_map(|j| violated(d[j], q.lb[j], q.ub[j]).map(|v| (m + j, v)));
        let all: Vec<(usize, (f64, Side, f64))> =
            rows.chain(bounds).filter(|(i, _)| !on_face[*i]).collect();
        let worst = all
            .iter()
            .max_by(|a, b| a.1.0.total_cmp(&b.1.0))
            .map(|w| w.0);
        let (first, rest): (Vec<_>, Vec<_>) = all.into_iter().partition(|v| Some(v.0) == worst);
        first
            .into_iter()
            .chain(rest.into_iter().filter(|v| v.0 >= m))
            .map(|(index, (_, side, target))| Active {
                index,
                target,
                side,
            })
            .collect()
    }
}

fn lerp(x: &mut Iterate, x1: &Iterate, t: f64) {
    let mix = |a: &mut Vec<f64>, b: &[f64]| {
        a.iter_mut().zip(b).for_each(|(a, b)| *a += t * (b - *a));
    };
    mix(&mut x.0, &x1.0);
    mix(&mut x.1, &x1.1);
    mix(&mut x.2, &x1.2);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strictly convex QP with 14 variables, 2 equalities and 6 two-sided inequalities,
    /// d = 0 feasible, the gradient pushing against rows and bounds.
    struct Case {
        hess: Vec<(usize, usize)>,
        h: Vec<f64>,
        jac: Vec<(usize, usize)>,
        j: Vec<f64>,
        g: Vec<f64>,
        c: Vec<f64>,
        cl: Vec<f64>,
        cu: Vec<f64>,
        lb: Vec<f64>,
        ub: Vec<f64>,
    }

    fn case(seed: u64) -> Case {
        let mut state = seed;
        let mut rand = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (n, m) = (14, 8);
        let mut hess = Vec::new();
        let mut h = Vec::new();
        for i in 0..n {
            hess.push((i, i));
            h.push(2.0 + rand());
            if i + 1 < n {
                hess.push((i, i + 1));
                h.push(0.3 * rand());
            }
        }
        let mut jac = Vec::new();
        let mut j = Vec::new();
        for r in 0..m {
            for col in 0..n {
                if (r + col) % 3 != 0 {
                    jac.push((r, col));
                    j.push(rand());
                }
            }
        }
        let c: Vec<f64> = (0..m).map(|_| 0.1 * rand()).collect();
        let (mut cl, mut cu) = (c.clone(), c.clone());
        for r in 2..m {
            cl[r] = c[r] - 0.2 - 0.1 * rand().abs();
            cu[r] = c[r] + 0.2 + 0.1 * rand().abs();
        }
        let g: Vec<f64> = (0..n).map(|_| 2.0 * rand()).collect();
        Case {
            hess,
            h,
            jac,
            j,
            g,
            c,
            cl,
            cu,
            lb: vec![-0.5; n],
            ub: vec![0.4; n],
        }
    }

    fn data(k: &Case) -> QpData<'_> {
        QpData {
            h: &k.h,
            g: &k.g,
            j: &k.j,
            c: &k.c,
            cl: &k.cl,
            cu: &k.cu,
            lb: &k.lb,
            ub: &k.ub,
            rho: 1e4,
            delta: 0.0,
            tol: 1e-9,
        }
    }

    #[test]
    fn warm_started_from_any_face_it_finds_the_interior_point_solution() {
        let mut checked = 0;
        for seed in 1..=20 {
            let k = case(seed);
            let (n, m) = (k.g.len(), k.c.len());
            let mut qp = ElasticQp::new(n, m, &k.hess, &k.jac, &k.cl, &k.cu);
            let q = data(&k);
            // The reference: Clarabel, polished on its active set.
            let ipm = qp.solve(&q).unwrap();
            let exact = qp.polish(&q, &ipm).expect("the reference polishes");
            let held = exact.lambda[2..].iter().chain(&exact.z);
            assert!(
                held.filter(|v| **v != 0.0).count() >= 3,
                "seed {seed}: too few inequalities and bounds active"
            );
            // Starts: no face, the solution's face, the solution's face on the wrong sides
            // (every row and bound active at the solution claimed at its other bound), and
            // Clarabel's answer itself, whose multipliers are all nonzero.
            let opposite = QpSolution {
                lambda: exact.lambda.iter().map(|v| -v).collect(),
                z: exact.z.iter().map(|v| -v).collect(),
                ..exact.clone()
            };
            let none = QpSolution {
                lambda: vec![0.0; m],
                z: vec![0.0; n],
                ..exact.clone()
            };
            assert!(
                ipm.lambda.iter().chain(&ipm.z).all(|v| *v != 0.0),
                "seed {seed}: an interior-point answer with zero multipliers"
            );
            for start in [&none, &exact, &opposite, &ipm] {
                let which = if std::ptr::eq(start, &none) {
                    "none"
                } else if std::ptr::eq(start, &exact) {
                    "exact"
                } else if std::ptr::eq(start, &opposite) {
                    "opposite"
                } else {
                    "interior point"
                };
                let s = qp
                    .dual_active_set(&q, start, std::ptr::eq(start, &ipm))
                    .unwrap_or_else(|e| panic!("seed {seed} from {which}: gave up: {e}"));
                let err = |a: &[f64], b: &[f64]| {
                    a.iter()
                        .zip(b)
                        .fold(0.0_f64, |e, (x, y)| e.max((x - y).abs()))
                };
                assert!(err(&s.d, &exact.d) < 1e-12, "seed {seed}: d {:?}", s.d);
                assert!(err(&s.lambda, &exact.lambda) < 1e-10, "seed {seed}");
                assert!(err(&s.z, &exact.z) < 1e-10, "seed {seed}");
                assert!(
                    err(&ipm.d, &exact.d) < 1e-5,
                    "seed {seed}: Clarabel disagrees"
                );
            }
            checked += 1;
        }
        assert_eq!(checked, 20);
    }

    /// min ½ h d² + g d with d ≤ `cap`, curvature h equal to δ: the face's system with δ gives
    /// half the Newton step, one proximal-point pass three quarters of it.
    fn flat_step(cap: f64) -> f64 {
        let mut qp = ElasticQp::new(1, 1, &[(0, 0)], &[(0, 0)], &[f64::NEG_INFINITY], &[cap]);
        let q = QpData {
            h: &[1e-6],
            g: &[-1e-6],
            j: &[1.0],
            c: &[0.0],
            cl: &[f64::NEG_INFINITY],
            cu: &[cap],
            lb: &[-100.0],
            ub: &[100.0],
            rho: 1e4,
            delta: 1e-6,
            tol: 1e-9,
        };
        let start = QpSolution {
            d: vec![0.0],
            s: vec![0.0],
            lambda: vec![0.0],
            z: vec![0.0],
            iterations: 0,
            status: QpStatus::Solved,
        };
        qp.dual_active_set(&q, &start, false).expect("solved").d[0]
    }

    #[test]
    fn the_last_faces_proximal_pass_is_taken_however_large_while_it_stays_feasible() {
        // The pass is half the step (polishing's test, 1 %, would refuse it).
        assert!((flat_step(10.0) - 0.75).abs() < 1e-9, "{}", flat_step(10.0));
        // Past the constraint it would be no KKT point: the step with δ stands.
        assert!((flat_step(0.6) - 0.5).abs() < 1e-9, "{}", flat_step(0.6));
    }

    #[test]
    fn an_inconsistent_subproblem_is_given_up() {
        // d0 + d1 = 1 with both variables at most 0.25: no feasible point.
        let mut qp = ElasticQp::new(2, 1, &[(0, 0), (1, 1)], &[(0, 0), (0, 1)], &[0.0], &[0.0]);
        let q = QpData {
            h: &[1.0, 1.0],
            g: &[0.0, 0.0],
            j: &[1.0, 1.0],
            c: &[-1.0],
            cl: &[0.0],
            cu: &[0.0],
            lb: &[-1.0, -1.0],
            ub: &[0.25, 0.25],
            rho: 1e4,
            delta: 0.0,
            tol: 1e-9,
        };
        let start = QpSolution {
            d: vec![0.0; 2],
            s: vec![0.0],
            lambda: vec![0.0],
            z: vec![0.0; 2],
            iterations: 0,
            status: QpStatus::Solved,
        };
        assert!(qp.dual_active_set(&q, &start, false).is_err());
    }
}
