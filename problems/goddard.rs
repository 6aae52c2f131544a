//! Goddard rocket: maximise the altitude reached by a vertically launched rocket, tf free.
//!
//! The COPS 3.0 `rocket` problem (Dolan, Moré & Munson, "Benchmarking Optimization Software
//! with COPS 3.0", Argonne ANL/MCS-TM-273, 2004, §10), in its dimensionless form: altitude in
//! Earth radii, mass in initial masses, time in √(h0/g0) units:
//!
//! ```text
//! maximise    h(tf)            (predyn minimises the Mayer cost −h(tf))
//! subject to  ḣ = v,  v̇ = (T − D(h, v))/m − g(h),  ṁ = −T/c,
//!             D = Dc v² exp(−hc (h − h0)/h0),  g = g0 (h0/h)²,
//!             h ≥ 1, v ≥ 0, 0.6 ≤ m ≤ 1, 0 ≤ T ≤ Tmax, tf ≥ 0,
//!             h(0) = 1, v(0) = 0, m(0) = 1, m(tf) = mc m0 = 0.6
//! ```
//!
//! | symbol | meaning | value (COPS) |
//! |---|---|---|
//! | h | altitude (state) | h0 = 1 |
//! | v | velocity (state) | v0 = 0 |
//! | m | mass (state) | m0 = 1 |
//! | T | thrust (control) | 0 ≤ T ≤ Tmax = Tc m0 g0 = 3.5 |
//! | g0 | gravity at h0 | 1 |
//! | hc, vc, mc, Tc | COPS constants | 500, 620, 0.6, 3.5 |
//! | c | exhaust speed ½√(g0 h0) | 0.5 |
//! | Dc | drag constant ½ vc m0/g0 | 310 |
//!
//! All quantities are dimensionless (units "1").
//!
//! Guess (COPS): h = 1, v_k = (k/N)(1 − k/N), m linear from 1 to 0.6, T = Tmax/2 = 1.75,
//! tf = 1; with the tf guess of 1 the COPS sequence in k/N is the function t(1 − t) of time.
//!
//! Reference: COPS reports h(tf) = 1.01283 for the trapezoidal rule with N = 400 (controls at
//! the nodes, free tf as one scalar, h = tf/N: exactly `Method::Trapezoidal`); an
//! independent solve gives 1.0128366077. Hermite–Simpson N = 400 gives 1.0128378116. The
//! optimal thrust is bang (T = Tmax), singular arc, then off (T = 0): the singular arc makes
//! the discrete optimum converge slowly with N and the discrete controls oscillate on it.
//!
//! What it taught the solver: fast local convergence needs the exact Hessian. Far from the
//! optimum the iterates behave well: h(tf) comes within 1e-5 of the optimum in about 25
//! iterations. Then, with the element-wise convexified (eigenvalue-mirrored, later clamped)
//! Hessian, convergence is linear on the singular arc. After 200 iterations the dual
//! residual is still 3e-6 to 1e-4 depending on the solver version, h(tf) = 1.0128361
//! (IterationLimit). Making the subproblem solve the exact Lagrangian Hessian whenever
//! Clarabel accepts it and the step descends on the merit function (element clamping only as
//! the fallback) converged in 21–94 iterations to 1.0128366123–1.0128366127, within 5e-9 of
//! the independent value, with the solver before the filter line search. With the filter
//! version it reaches 1.0128366637 (5e-8) in ~100 iterations, but the step box then
//! collapses to 1e-11 and the complementarity stalls at 1.5e-3 (NumericalFailure). What
//! fixed the trapezoidal solve: multipliers taken back from the augmented subproblem and
//! polishing Clarabel's answers on their active set; it now converges in 20 iterations to
//! 1.0128366124, 4.6e-9 from the independent value (18 iterations since the active-set face
//! step, 19 since the warm start drops interior-point multipliers below 1e-6 of the
//! largest). Hermite–Simpson N = 400 stops at the iteration limit on the singular arc
//! (`Acceptable` after 500 iterations, 3.6e-8 from its reference, within the 1e-7 the
//! library test allows, which solves both). It converged in 253 iterations for a while, but
//! only because the step box was opened fully after short steps whose model error fell below
//! a tolerance relative to |f|: a rule meant for linear-quadratic steps, firing at the margin
//! of rounding.

use crate::run;
use crate::{Endpoints, Guess, Horizon, Method, Point, Problem, Scalar, Var};

/// Initial altitude, velocity, mass and gravity (COPS).
pub const H0: f64 = 1.0;
pub const V0: f64 = 0.0;
pub const M0: f64 = 1.0;
pub const G0: f64 = 1.0;
/// COPS constants.
pub const TC: f64 = 3.5;
pub const HC: f64 = 500.0;
pub const VC: f64 = 620.0;
pub const MC: f64 = 0.6;
/// Derived constants (COPS): exhaust speed, drag constant, final mass, thrust limit.
pub const C: f64 = 0.5; // 0.5 √(g0 h0)
pub const DC: f64 = 0.5 * VC * M0 / G0;
pub const MF: f64 = MC * M0;
pub const TMAX: f64 = TC * M0 * G0;

pub const ENTRY: super::Entry = super::Entry {
    name: "goddard",
    summary: "Goddard rocket, max h(tf) (COPS 3.0 rocket: trapezoidal N = 400 gives 1.01283)",
    method: Method::Trapezoidal,
    intervals: 400,
    run: |o| run::plain(&Goddard, o),
};

/// The COPS Goddard rocket (every number is in the statement above).
pub struct Goddard;

impl Problem for Goddard {
    fn name(&self) -> &str {
        "goddard"
    }
    fn states(&self) -> Vec<Var> {
        vec![
            Var::new("h", "1").at_least(H0).initial(H0),
            Var::new("v", "1").at_least(0.0).scale(0.1).initial(V0),
            Var::new("m", "1")
                .bounds(MF, M0)
                .initial(M0)
                .final_value(MF),
        ]
    }
    fn controls(&self) -> Vec<Var> {
        vec![Var::new("T", "1").bounds(0.0, TMAX)]
    }
    fn horizon(&self) -> Horizon {
        Horizon::FreeFinal {
            t0: 0.0,
            lower: 0.0,
            upper: f64::INFINITY,
            guess: 1.0,
            scale: None,
        }
    }
    fn dynamics<D: Scalar>(&self, at: &Point<D>, dx: &mut [D]) {
        let (h, v, m, thrust) = (at.x[0], at.x[1], at.x[2], at.u[0]);
        let drag = v * v * DC * ((h - H0) * (-HC / H0)).exp();
        let g = (h / H0).powi(2).recip() * G0;
        dx[0] = v;
        dx[1] = (thrust - drag) / m - g;
        dx[2] = thrust * (-1.0 / C);
    }
    fn terminal_cost<D: Scalar>(&self, e: &Endpoints<D>) -> D {
        -e.xf[0]
    }
    fn guess(&self) -> Guess {
        // COPS: h = 1, v_k = (k/N)(1 − k/N), m linear, T = Tmax/2, with tf = 1 (so k/N = t).
        Guess::Function(Box::new(|t| {
            (
                vec![H0, t * (1.0 - t), M0 + (MF - M0) * t],
                vec![TMAX / 2.0],
            )
        }))
    }
}
