//! The paper-faithful variant of the lift (spec §6), `predyn solve lifting --variant paper`.
//!
//! The paper's own formulation, reproduced with the spline transcription
//! ([`crate::transcription::spline`]): each joint angle a clamped cubic B-spline with knots
//! 0, 0, 0, 0, T/2, T, T, T, T (5 control points), the torques their values at the 10 points
//! t_i = (i − 1) T / 9 — 75 variables — and at those points only:
//!
//! ```text
//! minimise  Σ_i τ1(t_i)²                                            (eq. 14-B)
//! subject to
//!   τ − ID(q, q̇, q̈) = 0       box weight only, τ_box = Jᵀ m_box g   (eqs. 12, 19)
//!   wrist(q(0)) = wrist_start, wrist(q(T)) = wrist_end              (eq. 18)
//!   y_w(t_i) ≥ y_w(t_{i−1})    elevating, difference form          (eqs. 16–17)
//!   box clearance ≥ 0          the 37 body points of the default    (eqs. 20–22)
//!   q_min ≤ q ≤ q_max, |τ| ≤ τ_max
//! ```
//!
//! with no rest conditions and no regulariser. What it shows (spec §6): the objective can be
//! driven to zero, the optimum is not unique (other guesses, other postures), and between
//! its points the motion is neither at rest at its ends nor balanced — the report says so
//! rather than asserting it.

use super::report::{self, Balance, Clearance};
use super::{BoxLoad, GUESS_POSTURE_DEG, JOINTS, Lifting, LiftingParams, WRIST};
use crate::Scalar;
use crate::run::{self, RunError, SolveOptions};
use crate::solution::Solution;
use crate::sqp::SqpStatus;
use crate::transcription::spline::{CostRule, Dof, SecondOrder, SplineMesh};
use crate::{Endpoints, Guess, Horizon, Point, Problem, Var};

/// The variant's name on the command line.
pub const NAME: &str = "paper";
/// Number of points t_i where the paper imposes everything (its "time sequences").
pub const POINTS: usize = 10;
/// Instants of the fine grid on which the report evaluates the motion between the points.
pub const FINE_SAMPLES: usize = 601;
/// "Objective ≈ 0": Σ τ1(t_i)² below this, N²·m².
pub const OBJECTIVE_TOL: f64 = 1e-8;
/// The rise y_w(t_i) − y_w(t_{i−1}) must be at least this, m.
pub const RISE_TOL: f64 = -1e-8;

// ANCHOR: paper_mesh
/// The paper's parameterisation: cubic B-splines with one interior knot at T/2 (5 control
/// points, the first and last at t = 0 and t = T), imposed at t_i = (i − 1) T / 9, with the
/// objective a sum over those points (eq. 14-B).
pub fn paper_mesh() -> SplineMesh {
    SplineMesh {
        degree: 3,
        interior_knots: vec![0.5],
        points: (0..POINTS)
            .map(|i| i as f64 / (POINTS - 1) as f64)
            .collect(),
        cost: CostRule::Sum,
    }
}
// ANCHOR_END: paper_mesh

/// Where the solve starts.
#[derive(Clone, Debug, PartialEq)]
pub enum PaperGuess {
    /// The same posture (degrees) throughout with its static torques, τ = ID(q, 0, 0); the
    /// default is the spec's posture (§5).
    Posture([f64; 5]),
    /// The default variant's inverse-kinematics warm start ([`Lifting::guess`]).
    WarmStart,
}

/// The lift as the paper poses it (spec §6).
pub struct LiftingPaper {
    /// The model, with the quasi-static box of eq. 12.
    pub lift: Lifting,
    pub guess: PaperGuess,
}

impl LiftingPaper {
    /// The paper variant of the task `params`, whose box load is always the paper's
    /// quasi-static one (`box_load` and `w_reg` do not apply), from the spec's posture.
    pub fn new(params: LiftingParams) -> Self {
        let params = LiftingParams {
            box_load: BoxLoad::Static,
            ..params
        };
        LiftingPaper {
            lift: Lifting::new(params),
            guess: PaperGuess::Posture(GUESS_POSTURE_DEG),
        }
    }
    /// The same problem from another guess.
    pub fn with_guess(mut self, guess: PaperGuess) -> Self {
        self.guess = guess;
        self
    }
}

// ANCHOR: paper_problem
impl Problem for LiftingPaper {
    fn name(&self) -> &str {
        "lifting"
    }
    /// The collocation problem's states without its rest conditions (the paper has none).
    fn states(&self) -> Vec<Var> {
        let free = |v: Var| Var {
            initial: None,
            terminal: None,
            ..v
        };
        self.lift.states().into_iter().map(free).collect()
    }
    fn controls(&self) -> Vec<Var> {
        self.lift.controls()
    }
    fn path_constraints(&self) -> Vec<Var> {
        let mut v: Vec<Var> = JOINTS
            .iter()
            .map(|j| Var::new(&format!("inverse dynamics {j}"), "N m").equal(0.0))
            .collect();
        v.extend(self.lift.points.iter().enumerate().map(|(i, _)| {
            Var::new(&format!("box clearance {i}"), "m")
                .at_least(0.0)
                .scale(0.1)
        }));
        v
    }
    fn boundary_constraints(&self) -> Vec<Var> {
        let (s, e) = (self.lift.params.wrist_start, self.lift.params.wrist_end);
        vec![
            Var::new("wrist x(0)", "m").equal(s[0]),
            Var::new("wrist y(0)", "m").equal(s[1]),
            Var::new("wrist x(T)", "m").equal(e[0]),
            Var::new("wrist y(T)", "m").equal(e[1]),
        ]
    }
    fn horizon(&self) -> Horizon {
        self.lift.horizon()
    }
    fn dynamics<D: Scalar>(&self, at: &Point<D>, dx: &mut [D]) {
        self.lift.dynamics(at, dx)
    }
    fn path<D: Scalar>(&self, at: &Point<D>, g: &mut [D]) {
        let (q, qd) = at.x.split_at(5);
        let (qdd, tau) = at.u.split_at(5);
        let id = self.lift.chain.inverse_dynamics(q, qd, qdd);
        for j in 0..5 {
            g[j] = tau[j] - id[j];
        }
        let wrist = self.lift.chain.point(q, WRIST, 0.0);
        let chain = &self.lift.chain;
        for (i, p) in chain.points(q, &self.lift.points).into_iter().enumerate() {
            g[5 + i] = self.lift.clearance(p, wrist);
        }
    }
    fn boundary<D: Scalar>(&self, e: &Endpoints<D>, b: &mut [D]) {
        b[..2].copy_from_slice(&self.lift.chain.point(&e.x0[..5], WRIST, 0.0));
        b[2..].copy_from_slice(&self.lift.chain.point(&e.xf[..5], WRIST, 0.0));
    }
    fn running_cost<D: Scalar>(&self, at: &Point<D>) -> D {
        at.u[5] * at.u[5]
    }
    fn guess(&self) -> Guess {
        match self.guess {
            PaperGuess::WarmStart => self.lift.guess(),
            PaperGuess::Posture(deg) => {
                let q: Vec<f64> = deg.iter().map(|d| d.to_radians()).collect();
                let tau = self.lift.chain.inverse_dynamics(&q, &[0.0; 5], &[0.0; 5]);
                let mut x = q;
                x.extend([0.0; 5]);
                let mut u = vec![0.0; 5];
                u.extend(tau);
                Guess::Constant { x, u }
            }
        }
    }
}

impl SecondOrder for LiftingPaper {
    fn dofs(&self) -> Vec<Dof> {
        (0..5)
            .map(|j| Dof {
                position: j,
                velocity: 5 + j,
                acceleration: j,
            })
            .collect()
    }
    fn step_constraints(&self) -> Vec<Var> {
        vec![Var::new("wrist rises", "m").at_least(0.0).scale(0.1)]
    }
    fn step<D: Scalar>(&self, _t: [D; 2], x: [&[D]; 2], _u: [&[D]; 2], _p: &[D], g: &mut [D]) {
        let y = |q: &[D]| self.lift.chain.point(&q[..5], WRIST, 0.0)[1];
        g[0] = y(x[1]) - y(x[0]);
    }
}
// ANCHOR_END: paper_problem

/// What the motion does between the points, on a fine time grid (spec §6: reported, not
/// asserted), with the torques the motion needs, ID(q, q̇, q̈).
#[derive(Clone, Debug, PartialEq)]
pub struct Between {
    /// max |τ1| and ∫τ1² dt (trapezoidal rule on the grid).
    pub ankle_peak: f64,
    pub ankle_integral: f64,
    /// Largest excess of the torque limits (N·m) and joint ranges (rad); 0 when they hold.
    pub torque_excess: f64,
    pub joint_excess: f64,
    /// min ẏ_w, m/s (the paper only asks the wrist to be higher at each point).
    pub min_wrist_vy: f64,
    /// The exact clearance at every instant of the grid.
    pub clearance: Clearance,
    /// max |q̇| at t = 0 and at t = T, rad/s (no rest conditions).
    pub speed_start: f64,
    pub speed_end: f64,
}

/// What the report of one solution says: the checks at its points and the motion between.
#[derive(Clone, Debug, PartialEq)]
pub struct Checks {
    /// At the points (and TMA, x_cop on the fine grid as well), as for the default variant.
    pub balance: Balance,
    /// Σ τ1(t_i)² over the solution's points.
    pub ankle_sum: f64,
    /// min y_w(t_i) − y_w(t_{i−1}) over consecutive points, m.
    pub min_rise: f64,
    pub between: Between,
    pub iterations: usize,
}

/// Evaluates a lifting solution (either variant) the way the paper variant is reported.
pub fn checks(lift: &Lifting, sol: &Solution) -> Checks {
    let chain = &lift.chain;
    let balance = report::balance(lift, sol, FINE_SAMPLES);
    let wrist_y: Vec<f64> = sol
        .states
        .iter()
        .map(|x| chain.point(&x[..5], WRIST, 0.0)[1])
        .collect();
    let min_rise = wrist_y
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    let p = &lift.params;
    let mut b = Between {
        ankle_peak: 0.0,
        ankle_integral: 0.0,
        torque_excess: 0.0,
        joint_excess: 0.0,
        min_wrist_vy: f64::INFINITY,
        clearance: report::min_clearance(lift, &sol.states[0][..5], sol.time[0]),
        speed_start: 0.0,
        speed_end: 0.0,
    };
    let speed = |x: &[f64]| x[5..10].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut prev: Option<(f64, f64)> = None;
    for &t in &balance.time {
        let (x, u) = report::sample(lift, sol, t);
        let tau1 = u[5];
        b.ankle_peak = b.ankle_peak.max(tau1.abs());
        if let Some((t0, s0)) = prev {
            b.ankle_integral += 0.5 * (t - t0) * (s0 + tau1 * tau1);
        }
        prev = Some((t, tau1 * tau1));
        for j in 0..5 {
            b.torque_excess = b.torque_excess.max(u[5 + j].abs() - p.torque_max[j]);
            let (lo, hi) = (
                p.joint_min_deg[j].to_radians(),
                p.joint_max_deg[j].to_radians(),
            );
            b.joint_excess = b.joint_excess.max(lo - x[j]).max(x[j] - hi);
        }
        b.min_wrist_vy = b
            .min_wrist_vy
            .min(chain.point_velocity(&x[..5], &x[5..10], WRIST, 0.0)[1]);
        let c = report::min_clearance(lift, &x[..5], t);
        if c.min < b.clearance.min {
            b.clearance = c;
        }
    }
    let (t0, tf) = (balance.time[0], balance.time[balance.time.len() - 1]);
    b.speed_start = speed(&report::sample(lift, sol, t0).0);
    b.speed_end = speed(&report::sample(lift, sol, tf).0);
    Checks {
        ankle_sum: sol.controls.iter().map(|u| u[5] * u[5]).sum(),
        min_rise,
        between: b,
        iterations: sol.iterations,
        balance,
    }
}

impl Checks {
    /// The conditions the paper's formulation imposes, which a solve of it must meet (the
    /// tests assert them): `(what, holds)`.
    pub fn imposed(&self) -> Vec<(&'static str, bool)> {
        let b = &self.balance;
        vec![
            ("converged", b.status == SqpStatus::Converged),
            ("objective ≈ 0", self.ankle_sum < OBJECTIVE_TOL),
            ("inverse dynamics", b.id_residual < report::ID_TOL),
            (
                "wrist",
                b.wrist_start_error.max(b.wrist_end_error) < report::WRIST_TOL,
            ),
            ("rising", self.min_rise >= RISE_TOL),
            ("clearance", b.clearance.min > -report::PENETRATION_TOL),
            (
                "bounds",
                b.joint_bound_violation.max(b.torque_bound_violation) <= report::BOUND_TOL,
            ),
        ]
    }
}

fn mark(ok: bool) -> &'static str {
    if ok { "[PASS]" } else { "[FAIL]" }
}

fn inside(r: (f64, f64), p: &LiftingParams) -> bool {
    r.0 >= p.heel && r.1 <= p.toe
}

/// The paper variant's summary: what its formulation imposes at its points, then what its
/// motion does between them, each marked PASS or FAIL, side by side with a collocation
/// solution of the default variant when one is given (`(label, checks)`).
pub fn summary_text(
    paper: &Checks,
    params: &LiftingParams,
    collocation: Option<(&str, &Checks)>,
) -> String {
    let cell = |ok: bool, text: String| format!("{} {text}", mark(ok));
    // How far the joint ranges (rad) and torque limits (N·m) are exceeded, 0 when they hold.
    let excess = |joint: f64, torque: f64| {
        cell(
            joint.max(torque) <= report::BOUND_TOL,
            format!("{:.1e}, {:.1e}", joint.max(0.0), torque.max(0.0)),
        )
    };
    // One row: the quantity, the paper variant's cell, the collocation solution's cell.
    type Row = (String, String, String);
    let rows_of = |c: &Checks, is_paper: bool| -> Vec<Row> {
        let b = &c.balance;
        let bos = format!("[{}, {}]", params.heel, params.toe);
        let cop = if b.cop_undefined > 0 {
            format!(" ({} instants with F_y ≤ 0)", b.cop_undefined)
        } else {
            String::new()
        };
        let w = &c.between;
        let objective = if is_paper {
            cell(c.ankle_sum < OBJECTIVE_TOL, format!("{:.3e}", c.ankle_sum))
        } else {
            format!(
                "       (its objective: ∫τ1² dt = {:.3e} + regulariser)",
                b.ankle_term
            )
        };
        vec![
            (
                "converged to KKT tolerance".into(),
                cell(
                    b.status == SqpStatus::Converged,
                    format!("{:?}, {} iterations", b.status, c.iterations),
                ),
                String::new(),
            ),
            (
                format!("objective Σ τ1(t_i)² ≈ 0 (< {OBJECTIVE_TOL:.0e} N²m²)"),
                objective,
                String::new(),
            ),
            (
                format!("inverse-dynamics residual (< {:.0e} N·m)", report::ID_TOL),
                cell(
                    b.id_residual < report::ID_TOL,
                    format!("{:.3e} N·m", b.id_residual),
                ),
                String::new(),
            ),
            (
                format!("wrist error at start, end (< {:.0e} m)", report::WRIST_TOL),
                cell(
                    b.wrist_start_error.max(b.wrist_end_error) < report::WRIST_TOL,
                    format!("{:.1e}, {:.1e} m", b.wrist_start_error, b.wrist_end_error),
                ),
                String::new(),
            ),
            (
                "rising: min y_w(t_i) − y_w(t_{i−1})".into(),
                cell(c.min_rise >= RISE_TOL, format!("{:+.4e} m", c.min_rise)),
                String::new(),
            ),
            (
                "box clearance (exact, 50 points/segment)".into(),
                cell(
                    b.clearance.min > -report::PENETRATION_TOL,
                    format!("{:+.3e} m", b.clearance.min),
                ),
                String::new(),
            ),
            (
                "bounds exceeded by (rad, N·m)".into(),
                excess(b.joint_bound_violation, b.torque_bound_violation),
                String::new(),
            ),
            (
                format!("TMA inside the base of support {bos} m"),
                cell(
                    inside(b.tma_range, params),
                    format!("[{:+.4}, {:+.4}] m", b.tma_range.0, b.tma_range.1),
                ),
                String::new(),
            ),
            (
                "x_cop inside the base of support".into(),
                cell(
                    b.cop_undefined == 0 && inside(b.cop_range, params),
                    format!("[{:+.4}, {:+.4}] m{cop}", b.cop_range.0, b.cop_range.1),
                ),
                String::new(),
            ),
            (
                "TMA with the box (information)".into(),
                format!(
                    "       [{:+.4}, {:+.4}] m",
                    b.tma_box_range.0, b.tma_box_range.1
                ),
                String::new(),
            ),
            (
                "ankle torque: max |τ1|, ∫τ1² dt".into(),
                format!(
                    "       {:.3} N·m, {:.3e} N²m²s",
                    w.ankle_peak, w.ankle_integral
                ),
                String::new(),
            ),
            (
                "box clearance at every instant".into(),
                cell(
                    w.clearance.min > -report::PENETRATION_TOL,
                    format!(
                        "{:+.3e} m at t = {:.3} s",
                        w.clearance.min, w.clearance.time
                    ),
                ),
                String::new(),
            ),
            (
                "min ẏ_w".into(),
                cell(
                    w.min_wrist_vy >= report::VY_TOL,
                    format!("{:+.3e} m/s", w.min_wrist_vy),
                ),
                String::new(),
            ),
            (
                "limits exceeded by (rad, N·m)".into(),
                excess(w.joint_excess, w.torque_excess),
                String::new(),
            ),
            (
                "at rest at start, end: max |q̇|".into(),
                cell(
                    w.speed_start.max(w.speed_end) < 1e-6,
                    format!("{:.3}, {:.3} rad/s", w.speed_start, w.speed_end),
                ),
                String::new(),
            ),
        ]
    };
    let mut rows = rows_of(paper, true);
    if let Some((_, c)) = collocation {
        for (row, other) in rows.iter_mut().zip(rows_of(c, false)) {
            row.2 = other.1;
        }
    }
    let width = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0) + 2;
    let col = rows.iter().map(|r| r.1.chars().count()).max().unwrap_or(0);
    let pad = |t: &str, w: usize| format!("{t}{}", " ".repeat(w.saturating_sub(t.chars().count())));
    let mut out = vec![format!(
        "lifting, paper variant (spec §6): cubic B-splines with 5 control points per joint, torques at {POINTS} points, Σ τ1(t_i)² = {:.3e}",
        paper.ankle_sum
    )];
    let right = collocation.map_or(String::new(), |(label, _)| label.to_string());
    // Rows 0..7 are imposed at the points, 7..10 are balance on the fine grid and at the
    // points, the rest describe the motion between the points.
    for (title, range) in [
        (
            format!("imposed by the paper, at its {POINTS} points:"),
            0..7,
        ),
        (
            format!(
                "reported, not imposed (spec §5's balance, on {FINE_SAMPLES} instants and the points):"
            ),
            7..10,
        ),
        (
            format!(
                "between the points, on {FINE_SAMPLES} instants (torques: ID(q, q̇, q̈) of the motion):"
            ),
            10..rows.len(),
        ),
    ] {
        out.push(if range.start == 0 {
            format!(
                "{}{}  {right}",
                pad(&title, width + 2),
                pad("paper variant", col)
            )
        } else {
            title
        });
        for r in &rows[range] {
            out.push(format!("  {}{}  {}", pad(&r.0, width), pad(&r.1, col), r.2));
        }
    }
    if collocation.is_none() {
        out.push(format!(
            "(no collocation solution in {COLLOCATION_DIR}/ to show beside it: `predyn solve lifting` writes one there)"
        ));
    }
    out.iter()
        .map(|l| format!("  {}\n", l.trim_end()))
        .collect()
}

/// Where `predyn solve lifting` writes the default variant's solution (from the working
/// directory), which the paper variant's summary compares with when it is there (it cannot
/// tell which parameter file that solve had: it checks it with the paper run's).
pub const COLLOCATION_DIR: &str = "out/lifting";

/// `predyn solve lifting --variant paper`: `--params` applies except `box_load` (always the
/// paper's quasi-static load) and `w_reg` (no regulariser), which are errors when set;
/// `--method` and `--intervals` do not apply (the command line refuses them).
pub fn run(params: LiftingParams, o: &SolveOptions) -> Result<run::Run, RunError> {
    if let Some(path) = &o.params {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let table: toml::Table = toml::from_str(&text).unwrap_or_default();
        for (key, why) in [
            ("box_load", "always the paper's quasi-static load (eq. 12)"),
            ("w_reg", "no regulariser: it minimises Σ τ1(t_i)² alone"),
        ] {
            if table.contains_key(key) {
                return Err(RunError::Params {
                    path: path.clone(),
                    message: format!("'{key}' does not apply to the paper variant ({why})"),
                });
            }
        }
    }
    let problem = LiftingPaper::new(params);
    let mut r = run::solve_spline(&problem, &paper_mesh(), o)?;
    report::extend(&problem.lift, &mut r)?;
    r.files
        .extend(super::opensim_files(&problem.lift, &r.solution)?);
    let paper = checks(&problem.lift, &r.solution);
    // The default variant's solution, when `predyn solve lifting` left one here.
    let other = Solution::read(std::path::Path::new(COLLOCATION_DIR))
        .ok()
        .filter(|s| s.problem == "lifting" && s.spline.is_none() && s.states[0].len() == 10);
    let default_lift = Lifting::new(LiftingParams {
        box_load: BoxLoad::Dynamic,
        ..problem.lift.params.clone()
    });
    let other = other.map(|s| {
        let label = format!(
            "collocation ({COLLOCATION_DIR}: {} N = {})",
            s.method.short(),
            s.intervals
        );
        (label, checks(&default_lift, &s))
    });
    r.report = summary_text(
        &paper,
        &problem.lift.params,
        other.as_ref().map(|(l, c)| (l.as_str(), c)),
    );
    Ok(r)
}
