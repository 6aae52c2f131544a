//! The problem API: what a problem file implements.
//!
//! A continuous-time optimal-control problem on `t ∈ [t0, tf]`:
//!
//! ```text
//! minimise    Φ(t0, tf, x(t0), x(tf), p) + ∫ L(t, x, u, p) dt
//! subject to  ẋ = f(t, x, u, p)
//!             g_lo ≤ g(t, x, u, p) ≤ g_hi                  (path)
//!             b_lo ≤ b(t0, tf, x(t0), x(tf), p) ≤ b_hi     (boundary)
//!             bounds on x, u, p and tf
//! ```
//!
//! Every model function is generic over [`Scalar`], so one definition gives values and, through
//! dual numbers, exact first and second derivatives.

use crate::Scalar;

/// One named quantity of a problem: a state, control, parameter or constraint.
///
/// Bounds default to unbounded; `scale` (a typical magnitude) defaults to one derived from the
/// bounds. Equal bounds make an equality.
#[derive(Clone, Debug, PartialEq)]
pub struct Var {
    pub name: String,
    pub unit: String,
    pub lower: f64,
    pub upper: f64,
    pub scale: Option<f64>,
}

impl Var {
    /// An unbounded quantity named `name` measured in `unit`.
    pub fn new(name: &str, unit: &str) -> Self {
        Var {
            name: name.to_string(),
            unit: unit.to_string(),
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            scale: None,
        }
    }
    /// Bounded by `lower ≤ v ≤ upper` (use ±infinity for a one-sided bound).
    pub fn bounds(mut self, lower: f64, upper: f64) -> Self {
        self.lower = lower;
        self.upper = upper;
        self
    }
    /// Fixed to `value` (an equality constraint, or a bound with no freedom).
    pub fn equal(self, value: f64) -> Self {
        self.bounds(value, value)
    }
    /// A lower bound only.
    pub fn at_least(self, lower: f64) -> Self {
        self.bounds(lower, f64::INFINITY)
    }
    /// An upper bound only.
    pub fn at_most(self, upper: f64) -> Self {
        self.bounds(f64::NEG_INFINITY, upper)
    }
    /// The typical magnitude used to scale this quantity in the NLP.
    pub fn scale(mut self, scale: f64) -> Self {
        self.scale = Some(scale);
        self
    }
    /// The scale actually used: the given one, else the largest finite bound magnitude, else 1.
    ///
    /// Bounds are the best information a solver has about magnitudes before it has seen a
    /// solution; a quantity bounded by ±400 N·m and one bounded by ±2 rad then both move by
    /// O(1) in the scaled problem.
    pub fn effective_scale(&self) -> f64 {
        if let Some(s) = self.scale {
            return s;
        }
        let m = [self.lower, self.upper]
            .iter()
            .filter(|b| b.is_finite())
            .fold(0.0_f64, |a, b| a.max(b.abs()));
        if m > 0.0 { m } else { 1.0 }
    }
}

/// The time horizon: `t0` is fixed; `tf` is fixed or a decision variable.
#[derive(Clone, Debug, PartialEq)]
pub enum Horizon {
    Fixed {
        t0: f64,
        tf: f64,
    },
    /// Free final time with bounds and an initial guess.
    FreeFinal {
        t0: f64,
        lower: f64,
        upper: f64,
        guess: f64,
    },
}

impl Horizon {
    pub fn t0(&self) -> f64 {
        match *self {
            Horizon::Fixed { t0, .. } | Horizon::FreeFinal { t0, .. } => t0,
        }
    }
    /// The final time used for the initial guess.
    pub fn tf_guess(&self) -> f64 {
        match *self {
            Horizon::Fixed { tf, .. } => tf,
            Horizon::FreeFinal { guess, .. } => guess,
        }
    }
    pub fn is_free(&self) -> bool {
        matches!(self, Horizon::FreeFinal { .. })
    }
}

/// The initial guess of the states and controls as functions of time.
pub enum Guess {
    /// The same states and controls at every time.
    Constant { x: Vec<f64>, u: Vec<f64> },
    /// States linear in time from `x0` to `xf`, controls constant.
    Linear {
        x0: Vec<f64>,
        xf: Vec<f64>,
        u: Vec<f64>,
    },
    /// Any function of time `t` returning `(x, u)`.
    Function(GuessFn),
}

/// A guess as a function of time returning `(x, u)`.
pub type GuessFn = Box<dyn Fn(f64) -> (Vec<f64>, Vec<f64>) + Send + Sync>;

impl Guess {
    /// The guess at time `t` of a horizon `[t0, tf]`.
    pub fn at(&self, t: f64, t0: f64, tf: f64) -> (Vec<f64>, Vec<f64>) {
        match self {
            Guess::Constant { x, u } => (x.clone(), u.clone()),
            Guess::Linear { x0, xf, u } => {
                let s = if tf > t0 { (t - t0) / (tf - t0) } else { 0.0 };
                let x = x0.iter().zip(xf).map(|(a, b)| a + s * (b - a)).collect();
                (x, u.clone())
            }
            Guess::Function(f) => f(t),
        }
    }
}

/// The endpoint quantities a boundary constraint or terminal cost sees.
#[derive(Clone, Copy, Debug)]
pub struct Endpoints<'a, D> {
    pub t0: D,
    pub tf: D,
    pub x0: &'a [D],
    pub xf: &'a [D],
    pub p: &'a [D],
}

/// An optimal-control problem. Implement the declarations and `dynamics`; everything else has a
/// default (no constraints, zero cost).
///
/// The output slices passed to `dynamics`, `path` and `boundary` have exactly the declared
/// lengths, zero-initialised.
pub trait Problem: Send + Sync {
    /// Short identifier used on the command line and in outputs.
    fn name(&self) -> &str;
    /// States with units, bounds and scales.
    fn states(&self) -> Vec<Var>;
    /// Controls with units, bounds and scales.
    fn controls(&self) -> Vec<Var>;
    /// Static parameters (time-invariant decision variables).
    fn parameters(&self) -> Vec<Var> {
        Vec::new()
    }
    /// Path constraints with their bounds, imposed at every collocation point.
    fn path_constraints(&self) -> Vec<Var> {
        Vec::new()
    }
    /// Bounds of path constraint `i` at normalised time `s ∈ [0, 1]` (0 at `t0`, 1 at `tf`);
    /// `declared` are the bounds of [`Problem::path_constraints`], used everywhere by default.
    ///
    /// Return infinite bounds to lift a constraint at a point, e.g. where the boundary
    /// conditions already imply it: a constraint imposed twice has no unique multiplier, and
    /// the SQP's Newton steps need one.
    fn path_bounds(&self, _i: usize, _s: f64, declared: (f64, f64)) -> (f64, f64) {
        declared
    }
    /// Boundary constraints with their bounds.
    fn boundary_constraints(&self) -> Vec<Var> {
        Vec::new()
    }
    /// Fixed or free final time.
    fn horizon(&self) -> Horizon;
    /// Initial guess of states and controls.
    fn guess(&self) -> Guess;
    /// Initial guess of the parameters (default: midpoint of finite bounds, else 0).
    fn parameter_guess(&self) -> Vec<f64> {
        self.parameters()
            .iter()
            .map(|v| match (v.lower.is_finite(), v.upper.is_finite()) {
                (true, true) => 0.5 * (v.lower + v.upper),
                (true, false) => v.lower,
                (false, true) => v.upper,
                _ => 0.0,
            })
            .collect()
    }

    /// Explicit dynamics `dx = f(t, x, u, p)`.
    fn dynamics<D: Scalar>(&self, t: D, x: &[D], u: &[D], p: &[D], dx: &mut [D]);
    /// Path constraint values `g(t, x, u, p)`.
    fn path<D: Scalar>(&self, _t: D, _x: &[D], _u: &[D], _p: &[D], _g: &mut [D]) {}
    /// Boundary constraint values `b(t0, tf, x(t0), x(tf), p)`.
    fn boundary<D: Scalar>(&self, _e: &Endpoints<D>, _b: &mut [D]) {}
    /// Running (Lagrange) cost integrand `L(t, x, u, p)`.
    fn running_cost<D: Scalar>(&self, _t: D, _x: &[D], _u: &[D], _p: &[D]) -> D {
        D::zero()
    }
    /// Terminal (Mayer) cost `Φ(t0, tf, x(t0), x(tf), p)`.
    fn terminal_cost<D: Scalar>(&self, _e: &Endpoints<D>) -> D {
        D::zero()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_comes_from_bounds_unless_given() {
        assert_eq!(Var::new("a", "m").effective_scale(), 1.0);
        assert_eq!(
            Var::new("a", "m").bounds(-400.0, 250.0).effective_scale(),
            400.0
        );
        assert_eq!(Var::new("a", "m").at_least(0.0).effective_scale(), 1.0);
        assert_eq!(
            Var::new("a", "m")
                .bounds(-1.0, 1.0)
                .scale(7.0)
                .effective_scale(),
            7.0
        );
    }

    #[test]
    fn linear_guess_interpolates() {
        let g = Guess::Linear {
            x0: vec![0.0, 10.0],
            xf: vec![1.0, 0.0],
            u: vec![3.0],
        };
        let (x, u) = g.at(1.5, 1.0, 3.0);
        assert_eq!(x, vec![0.25, 7.5]);
        assert_eq!(u, vec![3.0]);
    }
}
