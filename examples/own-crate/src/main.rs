//! A hanging chain (a catenary) as an optimal-control problem, defined in a crate of its own
//! and solved through predyn's library API.
//!
//! A chain of length L = 3 m hangs between the points (−1, 0) and (1, 0) m. With the
//! horizontal position x as the independent variable ("time"), its shape minimises the
//! potential energy per unit weight:
//!
//! ```text
//! minimise    ∫ y √(1 + u²) dx                     over x ∈ [−1, 1]
//! subject to  y' = u,  ℓ' = √(1 + u²)
//!             y(−1) = 0, y(1) = 0, ℓ(−1) = 0, ℓ(1) = L
//! ```
//!
//! | symbol | meaning | unit |
//! |---|---|---|
//! | y | height of the chain (state) | m |
//! | ℓ | length of chain up to x (state) | m |
//! | u | slope dy/dx (control) | 1 |
//!
//! Analytic optimum (the catenary): y = a cosh(x/a) − a cosh(1/a) with 2a sinh(1/a) = L, and
//! J* = a − (a L / 2) cosh(1/a) (the integral of y along the chain).
//!
//! `cargo run --release` solves it on 100 intervals (`cargo run --release -- N` on N),
//! compares the optimum with the analytic value and exits with an error if they disagree.

use predyn::sqp::{IterationLog, Observer};
use predyn::{Guess, Horizon, Method, Options, Point, Problem, Scalar, Var};
use std::process::ExitCode;

/// The chain's length, m.
const LENGTH: f64 = 3.0;

struct HangingChain;

impl Problem for HangingChain {
    fn name(&self) -> &str {
        "hanging_chain"
    }
    fn states(&self) -> Vec<Var> {
        vec![
            Var::new("y", "m").initial(0.0).final_value(0.0),
            Var::new("length", "m").initial(0.0).final_value(LENGTH),
        ]
    }
    fn controls(&self) -> Vec<Var> {
        vec![Var::new("slope", "1")]
    }
    fn horizon(&self) -> Horizon {
        Horizon::Fixed { t0: -1.0, tf: 1.0 }
    }
    fn dynamics<D: Scalar>(&self, at: &Point<D>, dx: &mut [D]) {
        let u = at.u[0];
        dx[0] = u;
        dx[1] = (u * u + 1.0).sqrt();
    }
    fn running_cost<D: Scalar>(&self, at: &Point<D>) -> D {
        let u = at.u[0];
        at.x[0] * (u * u + 1.0).sqrt()
    }
    /// A sagging parabola: the straight line between the ends (the declarations' default
    /// guess) is shorter than the chain and has no slope to start from.
    fn guess(&self) -> Guess {
        Guess::Function(Box::new(|x| {
            let sag = 1.0;
            (
                vec![sag * (x * x - 1.0), LENGTH * (x + 1.0) / 2.0],
                vec![2.0 * sag * x],
            )
        }))
    }
}

/// The catenary's parameter a, from 2a sinh(1/a) = L by bisection (the left side falls
/// monotonically from infinity to 2 as a grows).
fn catenary_parameter() -> f64 {
    let excess = |a: f64| 2.0 * a * (1.0 / a).sinh() - LENGTH;
    let (mut lo, mut hi) = (0.05, 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if excess(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Counts the iterations as they happen: an observer is how a program follows a solve.
struct Count(usize);

impl Observer for Count {
    fn iteration(&mut self, _log: &IterationLog) {
        self.0 += 1;
    }
}

fn main() -> ExitCode {
    let a = catenary_parameter();
    let exact = a - 0.5 * a * LENGTH * (1.0 / a).cosh();
    let intervals = match std::env::args().nth(1).map(|a| a.parse::<usize>()) {
        None => 100,
        Some(Ok(n)) if n > 0 => n,
        Some(_) => {
            eprintln!("error: the argument is the number of mesh intervals, a positive integer");
            return ExitCode::FAILURE;
        }
    };
    let options = Options::default()
        .method(Method::HermiteSimpson)
        .intervals(intervals)
        .tol(1e-10);
    let mut count = Count(0);
    let solution = match predyn::solve_with(&HangingChain, &options, &mut count) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let error = (solution.objective - exact).abs() / exact.abs();
    let sag = solution.sample(0.0).0[0];
    let sag_exact = a - a * (1.0 / a).cosh();
    println!(
        "hanging chain: {:?} after {} iterations ({} observed) in {:.3} s",
        solution.status, solution.iterations, count.0, solution.solve_seconds
    );
    println!("  energy J = {:.10} (catenary {exact:.10}, relative error {error:.1e})", solution.objective);
    println!("  sag y(0) = {sag:.8} m (catenary {sag_exact:.8} m)");
    if solution.status.is_success() && error < 1e-7 && (sag - sag_exact).abs() < 1e-6 {
        ExitCode::SUCCESS
    } else {
        eprintln!("the solution does not match the catenary");
        ExitCode::FAILURE
    }
}
