//! The reference-problem library: every problem solved at its registered configuration (and
//! its secondary reference configurations), compared with the published, independent or
//! analytic values of [`predyn::reference::REFERENCES`], and its solution summarised in an
//! insta snapshot (status, objective to 8 significant digits, final time, states and controls
//! at a few times sampled with `Solution::sample`).
//!
//! Maximisations (Goddard, glider) are solved as minimisations of the negative: their
//! objective in the snapshots is negative, the compared quantity is its negative.

use predyn::problems;
use predyn::reference::{self, Reference};
use predyn::solution::Solution;
use predyn::sqp::SqpSettings;
use predyn::transcription::Method;

/// A value rounded to `digits` significant digits; values below `1e-6` in magnitude print 0
/// (they are zero to the solver's accuracy: e.g. the brachistochrone's θ(0), on which the
/// cost depends only to second order).
fn round(v: f64, digits: usize) -> String {
    if v.abs() < 1e-6 {
        return "0".into();
    }
    format!("{v:.prec$e}", prec = digits - 1)
}

/// The snapshot text: status, objective, final time, and the states (6 digits) and controls
/// (4 digits, when `controls`) at the fractions `at` of the horizon.
fn summary(s: &Solution, at: &[f64], controls: bool) -> String {
    summary_digits(s, at, controls, (6, 8))
}

/// [`summary`] with states to `digits` significant digits, controls to `digits − 2` and the final
/// time to `tf_digits` (the sampling instants, fractions of it, to one digit less and at most
/// 6). A state below the resolution of its largest value on the trajectory at those digits
/// prints 0: it is zero at that precision (Goddard's v(tf), zero at the apex, is 6e-6 at
/// N = 400, and its rounding noise would fail the snapshot on no real change).
fn summary_digits(
    s: &Solution,
    at: &[f64],
    controls: bool,
    (digits, tf_digits): (usize, usize),
) -> String {
    let mut out = format!(
        "problem: {} ({} N = {})\nstatus: {:?}\nobjective: {}\nfinal time: {}\n",
        s.problem,
        s.method.short(),
        s.intervals,
        s.status,
        round(s.objective, 8),
        round(s.final_time, tf_digits)
    );
    let t0 = s.time[0];
    let resolution: Vec<f64> = (0..s.state_names.len())
        .map(|k| {
            let largest = s.states.iter().fold(0.0_f64, |a, x| a.max(x[k].abs()));
            largest * 10f64.powi(1 - digits as i32)
        })
        .collect();
    for &f in at {
        let t = t0 + f * (s.final_time - t0);
        let (x, u) = s.sample(t);
        let mut line = format!("t = {}:", round(t, (tf_digits - 1).min(6)));
        for ((n, &v), &res) in s.state_names.iter().zip(&x).zip(&resolution) {
            let v = if v.abs() < res { 0.0 } else { v };
            line.push_str(&format!(" {n} = {}", round(v, digits)));
        }
        if controls {
            for (n, v) in s.control_names.iter().zip(&u) {
                line.push_str(&format!(" {n} = {}", round(*v, digits - 2)));
            }
        }
        out.push_str(&line);
        out.push('\n');
    }
    out
}

/// Solves `problem` at every configuration it has references for, checks each reference,
/// and returns the solution at the registered configuration.
fn solve_and_compare(problem: &str) -> Solution {
    let entry = problems::find(problem).expect("registered");
    let refs: Vec<&Reference> = reference::references_of(problem).collect();
    assert!(
        refs.iter()
            .any(|r| r.primary && r.method == entry.method && r.intervals == entry.intervals),
        "{problem}: no reference at the registered configuration"
    );
    let mut configs: Vec<(Method, usize)> = vec![(entry.method, entry.intervals)];
    for r in &refs {
        if !configs.contains(&(r.method, r.intervals)) {
            configs.push((r.method, r.intervals));
        }
    }
    let mut primary = None;
    for (method, n) in configs {
        let s = reference::solve(problem, method, n).expect("runs");
        assert!(
            s.status.is_success(),
            "{problem} {} N = {n}: {:?} after {} iterations: {}",
            method.short(),
            s.status,
            s.iterations,
            s.message
        );
        // One that can get no better ends 15 iterations after its best iterate, not at the
        // iteration limit (Goddard HS N = 400 and the glider trapezoidal N = 400 did).
        assert!(
            s.iterations < SqpSettings::default().max_iter,
            "{problem} {} N = {n}: {:?} at the iteration limit: {}",
            method.short(),
            s.status,
            s.message
        );
        for r in refs
            .iter()
            .filter(|r| r.method == method && r.intervals == n)
        {
            let d = r.rel_diff(&s);
            eprintln!(
                "{problem} {} N = {n}: {} = {:.12} vs {:.12} ({}), rel. diff {d:.2e}, {} iterations",
                method.short(),
                r.quantity,
                r.measured(&s),
                r.value,
                r.source,
                s.iterations
            );
            assert!(
                d <= r.rel_tol,
                "{problem} {} N = {n}: {} = {:.12}, reference {:.12} ({}): rel. diff {d:.2e} > {:.0e}",
                method.short(),
                r.quantity,
                r.measured(&s),
                r.value,
                r.source,
                r.rel_tol
            );
        }
        if primary.is_none() {
            primary = Some(s);
        }
    }
    primary.expect("the registered configuration is solved first")
}

const FRACTIONS: [f64; 5] = [0.0, 0.2, 0.4, 0.8, 1.0];

#[test]
fn brachistochrone() {
    let s = solve_and_compare("brachistochrone");
    // The cycloid arrives climbing: the final direction is past horizontal (≈ 100.5°).
    let theta_f = s.sample(s.final_time).1[0].to_degrees();
    assert!((theta_f - 100.5).abs() < 0.5, "final θ = {theta_f}°");
    let y_min = s.states.iter().map(|x| x[1]).fold(f64::INFINITY, f64::min);
    assert!(
        y_min < 5.0,
        "the path dips below the end point: min y = {y_min}"
    );
    insta::assert_snapshot!(summary(&s, &FRACTIONS, true));
}

#[test]
fn min_time() {
    let s = solve_and_compare("min_time");
    // Bang-bang: u = +1 before the switch at t = 1, −1 after it.
    let (x, u) = s.sample(0.5);
    assert!(
        (u[0] - 1.0).abs() < 1e-6 && (x[1] - 0.5).abs() < 1e-6,
        "{x:?} {u:?}"
    );
    let (x, u) = s.sample(1.5);
    assert!(
        (u[0] + 1.0).abs() < 1e-6 && (x[1] - 0.5).abs() < 1e-6,
        "{x:?} {u:?}"
    );
    // (At the switch node itself the discrete optimum has u = 0, the mean of the two arcs,
    // so v there is 1 − h/6 rather than 1: Simpson's rule weighs that node's control.)
    insta::assert_snapshot!(summary(&s, &[0.0, 0.25, 0.5, 0.75, 1.0], true));
}

#[test]
fn goddard() {
    let s = solve_and_compare("goddard");
    // Full thrust at lift-off, none at the end (coasting to the apex), empty tank.
    let m_f = *s.states.last().unwrap().get(2).unwrap();
    assert!((m_f - 0.6).abs() < 1e-9);
    assert!((s.controls[0][0] - 3.5).abs() < 1e-6);
    assert!(s.controls.last().unwrap()[0].abs() < 1e-6);
    // The thrust on the singular arc is poorly determined: states only. So is the final time
    // (h is flat in it at the apex, where v = 0: two converged solves differed by 3e-6 in
    // tf), hence 4 digits, 5 for tf.
    insta::assert_snapshot!(summary_digits(&s, &FRACTIONS, false, (4, 5)));
}

#[test]
fn glider() {
    let s = solve_and_compare("glider");
    insta::assert_snapshot!(summary(&s, &FRACTIONS, true));
}

#[test]
fn cart_pole() {
    let s = solve_and_compare("cart_pole");
    insta::assert_snapshot!(summary(&s, &[0.0, 0.25, 0.5, 0.75, 1.0], true));
}

#[test]
fn bryson_denham() {
    let s = solve_and_compare("bryson_denham");
    // The constrained arc: x = ℓ, u = 0 on [0.3, 0.7]; the analytic first arc before it.
    // Inside the arc the bound x ≤ ℓ is weakly active (the state-constraint multiplier has
    // atoms at the junctions only): an earlier solver stopped at tol = 1e-8 with x a few 1e-6
    // below ℓ there (u ≈ 2e-4, costing ≈ 2e-8 in J), hence the loose tolerances here.
    let (x, u) = s.sample(0.5);
    assert!(
        (x[0] - 0.1).abs() < 1e-5 && u[0].abs() < 1e-3,
        "{x:?} {u:?}"
    );
    let t = 0.15;
    let x_exact = 0.1 * (1.0 - (1.0 - t / 0.3_f64).powi(3));
    assert!((s.sample(t).0[0] - x_exact).abs() < 1e-5);
    // The arcs are weakly determined at the 1e-5 level (see above): 4 digits, and no sample
    // inside the constrained arc, which the assertions cover.
    insta::assert_snapshot!(summary_digits(&s, &[0.0, 0.15, 0.85, 1.0], true, (4, 8)));
}

#[test]
fn sliding_mass() {
    let s = solve_and_compare("sliding_mass");
    // Bang-bang: +50 N to 0.2 s, then −50 N.
    assert!((s.sample(0.1).1[0] - 50.0).abs() < 1e-5);
    assert!((s.sample(0.3).1[0] + 50.0).abs() < 1e-5);
    insta::assert_snapshot!(summary(&s, &[0.0, 0.25, 0.5, 0.75, 1.0], true));
}

#[test]
fn van_der_pol() {
    let s = solve_and_compare("van_der_pol");
    insta::assert_snapshot!(summary(&s, &FRACTIONS, true));
}
