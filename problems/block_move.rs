//! Block move: the simplest optimal-control problem with a known answer.
//!
//! A unit mass on a frictionless line moves from rest at x = 0 to rest at x = 1 in one
//! second with the least control effort (Kelly 2017, "An Introduction to Trajectory
//! Optimization", SIAM Review 59(4), §2):
//!
//! ```text
//! minimise    ∫₀¹ u² dt
//! subject to  ẋ = v,  v̇ = u,
//!             x(0) = 0, v(0) = 0, x(1) = 1, v(1) = 0
//! ```
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | x | position (state) | m |
//! | v | velocity (state) | m/s |
//! | u | force per unit mass (control) | m/s² |
//!
//! Analytic optimum: u(t) = 6 − 12t, x(t) = 3t² − 2t³, J = 12. It is a convex QP once
//! transcribed: the SQP's first step is held to its initial step box (1 in scaled variables,
//! and u(0) = 6), shows the quadratic model and the linearised constraints exact, and the
//! second, with the box opened fully, lands on the optimum.
//!
//! What it taught the solver: nothing broke here; it is the smoke test of the whole chain.

// ANCHOR: imports
use crate::run::{self, RunError, SolveOptions};
use crate::{Endpoints, Guess, Horizon, Method, Problem, Scalar, Var};
// ANCHOR_END: imports

// ANCHOR: entry
pub const ENTRY: super::Entry = super::Entry {
    name: "block_move",
    summary: "move a unit mass by 1 m in 1 s with least effort (analytic J = 12)",
    method: Method::HermiteSimpson,
    intervals: 20,
    run: |o: &SolveOptions| -> Result<run::Run, RunError> {
        run::no_params_or_variant("block_move", o)?;
        run::solve(&BlockMove, o)
    },
};
// ANCHOR_END: entry

// ANCHOR: problem
// ANCHOR: struct
/// The block-move problem (no parameters: every number is in the statement above).
pub struct BlockMove;

impl Problem for BlockMove {
    // ANCHOR_END: struct
    // ANCHOR: name
    fn name(&self) -> &str {
        "block_move"
    }
    // ANCHOR_END: name
    // ANCHOR: variables
    fn states(&self) -> Vec<Var> {
        vec![Var::new("x", "m"), Var::new("v", "m/s")]
    }
    fn controls(&self) -> Vec<Var> {
        vec![Var::new("u", "m/s^2")]
    }
    // ANCHOR_END: variables
    // ANCHOR: horizon
    fn horizon(&self) -> Horizon {
        Horizon::Fixed { t0: 0.0, tf: 1.0 }
    }
    // ANCHOR_END: horizon
    // ANCHOR: boundary_constraints
    fn boundary_constraints(&self) -> Vec<Var> {
        vec![
            Var::new("x(0)", "m").equal(0.0),
            Var::new("v(0)", "m/s").equal(0.0),
            Var::new("x(1)", "m").equal(1.0),
            Var::new("v(1)", "m/s").equal(0.0),
        ]
    }
    // ANCHOR_END: boundary_constraints
    // ANCHOR: dynamics
    fn dynamics<D: Scalar>(&self, _t: D, x: &[D], u: &[D], _p: &[D], dx: &mut [D]) {
        dx[0] = x[1];
        dx[1] = u[0];
    }
    // ANCHOR_END: dynamics
    // ANCHOR: boundary
    fn boundary<D: Scalar>(&self, e: &Endpoints<D>, b: &mut [D]) {
        b[0] = e.x0[0];
        b[1] = e.x0[1];
        b[2] = e.xf[0];
        b[3] = e.xf[1];
    }
    // ANCHOR_END: boundary
    // ANCHOR: running_cost
    fn running_cost<D: Scalar>(&self, _t: D, _x: &[D], u: &[D], _p: &[D]) -> D {
        u[0] * u[0]
    }
    // ANCHOR_END: running_cost
    // ANCHOR: guess
    fn guess(&self) -> Guess {
        Guess::Linear {
            x0: vec![0.0, 0.0],
            xf: vec![1.0, 0.0],
            u: vec![0.0],
        }
    }
    // ANCHOR_END: guess
}
// ANCHOR_END: problem
