"""The lifting problem of ../shared/specs/lifting.md, §1–4, in CasADi + IPOPT.

An independent implementation for `peer/compare`: the same formulation as predyn's
`problems/lifting.rs` (Hermite–Simpson, separated form), written from the spec and not from
predyn's code. It differs where a peer would: inverse dynamics in Kane's form of the
Euler–Lagrange equations, Σ J_vᵀ m (a + g ŷ) + J_ωᵀ I α over the segments, the head and the
box (a point mass at the wrist: τ_box = Jᵀ m_box (a_w − g)), with CasADi's symbolic
Jacobians rather than recursive Newton–Euler; IPOPT's own scaling and its exact Hessian.

It prints one JSON line per solve: mesh, status, iterations, objective and its two terms,
the seconds to build the expression graph and the solver, and IPOPT's own seconds.

    python3 peer/lifting_casadi.py -n 50            # from the spec's guess
    python3 peer/lifting_casadi.py -n 50,200        # then N = 200 from the N = 50 solution
    python3 peer/lifting_casadi.py --check out/lifting/solution.json

`--check` takes a predyn solution (HS) and evaluates it in this formulation: the objective and
the largest constraint and bound violation. Then IPOPT starts from it, warm (barrier
parameter 1e-9, no push into the interior), and reports where it ends: at the same point if
predyn's is a local optimum of this formulation.
"""

import argparse
import json
import math
import time

import casadi as ca
import numpy as np

# Spec §1, Table 3: length, mass, COM from the proximal joint, inertia about the COM.
LENGTH = [0.50, 0.46, 0.66, 0.32, 0.30]
MASS = [9.68, 33.48, 41.65, 6.36, 4.80]
COM = [0.147, 0.209, 0.360, 0.144, 0.130]
INERTIA = [0.183, 0.505, 0.325, 0.070, 0.035]
HEAD = dict(length=0.12, mass=6.00, com=0.058, inertia=0.009)
# Spec §2, §4, §7.
G = 9.81
BOX = dict(mass=9.0, depth=0.370, height=0.365)
WRIST_START = (0.490, 0.365)
WRIST_END = (0.460, 1.370)
DURATION = 1.2
W_REG = 1.0
Q_MIN = [55, 0, -20, -240, 0]
Q_MAX = [110, 150, 130, -10, 150]
TAU_MAX = [250, 350, 400, 150, 100]
SHARPNESS = 100.0
SAMPLES = 10
GUESS_DEG = [75, 70, 80, -140, 60]


def e(phi):
    return ca.vertcat(ca.cos(phi), ca.sin(phi))


def angles(q):
    """Absolute segment angles (spec §1): the 180° twist of the hip flips its sense."""
    p1 = q[0]
    p2 = p1 + q[1]
    p3 = p2 - q[2]
    p4 = p3 + q[3]
    p5 = p4 + q[4]
    return [p1, p2, p3, p4, p5]


def joints(q):
    """Ankle, knee, hip, shoulder, elbow, wrist."""
    phi = angles(q)
    pts = [ca.vertcat(0, 0)]
    for i in range(5):
        pts.append(pts[-1] + LENGTH[i] * e(phi[i]))
    return pts, phi


def model():
    q = ca.SX.sym("q", 5)
    qd = ca.SX.sym("qd", 5)
    qdd = ca.SX.sym("qdd", 5)
    pts, phi = joints(q)
    bodies = [(pts[i] + COM[i] * e(phi[i]), phi[i], MASS[i], INERTIA[i]) for i in range(5)]
    bodies.append((pts[2] + (LENGTH[2] + HEAD["com"]) * e(phi[2]), phi[2], HEAD["mass"], HEAD["inertia"]))
    # Generalised forces of the body's inertia and weight, Σ J_vᵀ m (a + g ŷ) + J_ωᵀ I α
    # (Kane's form of the Euler–Lagrange equations; the box a point mass at the wrist).
    tau = 0
    for r, ang, m, inertia in bodies + [(pts[5], None, BOX["mass"], 0.0)]:
        jv = ca.jacobian(r, q)
        acc = ca.jtimes(ca.mtimes(jv, qd), q, qd) + ca.mtimes(jv, qdd)
        tau += m * ca.mtimes(jv.T, acc + ca.vertcat(0, G))
        if ang is not None:
            jw = ca.jacobian(ang, q)
            tau += inertia * jw.T * ca.mtimes(jw, qdd)
    inverse_dynamics = ca.Function("id", [q, qd, qdd], [tau])
    wrist = pts[5]
    vw = ca.jtimes(wrist, q, qd)
    # Collision samples (spec §4): shank, thigh, trunk at fractions 0, 1/9, …, 1 of their length
    # (a shared joint once), and the head on the trunk axis to 0.12 m beyond the shoulder.
    samples = []
    fr = [k / (SAMPLES - 1) for k in range(SAMPLES)]
    for seg in range(3):
        for k in range(0 if seg == 0 else 1, SAMPLES):
            samples.append(pts[seg] + fr[k] * LENGTH[seg] * e(phi[seg]))
    for k in range(1, SAMPLES):
        samples.append(pts[3] + fr[k] * HEAD["length"] * e(phi[2]))
    x_e = wrist[0] - BOX["depth"] / 2
    top, bot = wrist[1], wrist[1] - BOX["height"]
    clearance = []
    for p in samples:
        a = ca.vertcat(x_e - p[0], p[1] - top, bot - p[1])
        m = ca.mmax(a)
        clearance.append(ca.log(ca.sum1(ca.exp(SHARPNESS * (a - m)))) / SHARPNESS + m - math.log(3) / SHARPNESS)
    kin = ca.Function("kin", [q, qd], [wrist, vw[1], ca.vertcat(*clearance)])
    return inverse_dynamics, kin, len(samples)


def times(n):
    h = DURATION / n
    return h, np.linspace(0.0, DURATION, 2 * n + 1)


def spec_guess(n, inverse_dynamics):
    q = np.radians(GUESS_DEG)
    tau = np.array(inverse_dynamics(q, np.zeros(5), np.zeros(5))).ravel()
    row = np.concatenate([q, np.zeros(5), np.zeros(5), tau])
    return np.tile(row, (2 * n + 1, 1))


def point_function(inverse_dynamics, kin):
    """One collocation point's outputs, (x, u) ↦ (ID residual, ẏ_w, clearances, ẋ, L, τ1²)."""
    x = ca.SX.sym("x", 10)
    u = ca.SX.sym("u", 10)
    q, qd, qdd, tau = x[:5], x[5:], u[:5], u[5:]
    _, ydot, clear = kin(q, qd)
    running = tau[0] ** 2 + W_REG * sum((tau[i] / TAU_MAX[i]) ** 2 for i in range(5))
    return ca.Function(
        "point",
        [x, u],
        [tau - inverse_dynamics(q, qd, qdd), ydot, clear, ca.vertcat(qd, qdd), running, tau[0] ** 2],
    )


def build(n, inverse_dynamics, kin, n_clear, warm=False):
    """The NLP over the 2n + 1 points (nodes and midpoints), each point's function mapped over
    them (CasADi differentiates the map as a map, so the graph stays small)."""
    h, _ = times(n)
    npt = 2 * n + 1
    w = ca.MX.sym("w", 20, npt)
    res, ydot, clear, f, running, ankle = point_function(inverse_dynamics, kin).map(npt)(w[:10, :], w[10:, :])
    x = w[:10, :]
    a, m, b = x[:, 0:-2:2], x[:, 1:-1:2], x[:, 2::2]
    fa, fm, fb = f[:, 0:-2:2], f[:, 1:-1:2], f[:, 2::2]
    simpson = lambda v: h / 6 * (ca.sum2(v[:, 0:-2:2]) + 4 * ca.sum2(v[:, 1:-1:2]) + ca.sum2(v[:, 2::2]))
    w0, _, _ = kin(x[:5, 0], x[5:, 0])
    wf, _, _ = kin(x[:5, -1], x[5:, -1])
    g = [
        ca.vec(res),
        ca.vec(ydot[:, 1:-1]),
        ca.vec(clear),
        ca.vec(m - (a + b) / 2 - h / 8 * (fa - fb)),
        ca.vec(b - a - h / 6 * (fa + 4 * fm + fb)),
        w0 - ca.DM(WRIST_START),
        wf - ca.DM(WRIST_END),
        x[5:, 0],
        x[5:, -1],
    ]
    lbg = [0] * (5 * npt) + [0] * (npt - 2) + [0] * (n_clear * npt) + [0] * (20 * n) + [0] * 14
    ubg = [0] * (5 * npt) + [ca.inf] * (npt - 2) + [ca.inf] * (n_clear * npt) + [0] * (20 * n) + [0] * 14
    lo = np.concatenate([np.radians(Q_MIN), [-np.inf] * 10, -np.array(TAU_MAX, float)])
    hi = np.concatenate([np.radians(Q_MAX), [np.inf] * 10, np.array(TAU_MAX, float)])
    cost = simpson(running)
    wv = ca.vec(w)
    nlp = {"x": wv, "f": cost, "g": ca.vertcat(*g)}
    # expand: the graph in CasADi's scalar form, evaluated about three times faster than as
    # mapped matrix expressions, at a few seconds of build.
    opts = {"expand": True, "print_time": 0, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    if warm:
        opts.update(
            {
                "ipopt.mu_init": 1e-9,
                "ipopt.warm_start_init_point": "yes",
                "ipopt.bound_push": 1e-12,
                "ipopt.bound_frac": 1e-12,
            }
        )
    solver = ca.nlpsol("lifting", "ipopt", nlp, opts)
    terms = ca.Function("terms", [wv], [simpson(ankle), cost - simpson(ankle)])
    return solver, np.tile(lo, npt), np.tile(hi, npt), lbg, ubg, terms


def resample(rows, n):
    """A solution on 2m + 1 points, linearly interpolated to the 2n + 1 points of N = n."""
    _, t_old = times((rows.shape[0] - 1) // 2)
    _, t_new = times(n)
    return np.column_stack([np.interp(t_new, t_old, rows[:, c]) for c in range(rows.shape[1])])


def check(path, inverse_dynamics, kin, n_clear):
    with open(path) as f:
        s = json.load(f)
    if s["problem"] != "lifting" or s["method"] != "hermite-simpson":
        raise SystemExit(f"{path}: not a Hermite-Simpson lifting solution")
    n = s["intervals"]
    w = np.column_stack([np.array(s["states"]), np.array(s["controls"])]).ravel()
    solver, lo, hi, lbg, ubg, terms = build(n, inverse_dynamics, kin, n_clear, warm=True)
    at = solver.oracle()(x=w, p=[])
    g = np.array(at["g"]).ravel()
    lbg, ubg = np.array(lbg, float), np.array(ubg, float)
    violation = max(np.max(np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0)), np.max(lo - w), np.max(w - hi))
    sol = solver(x0=np.clip(w, lo, hi), lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
    stats = solver.stats()
    move = (np.array(sol["x"]).ravel() - w).reshape(-1, 20)
    print(
        json.dumps(
            {
                "intervals": n,
                "predyn_objective": s["objective"],
                "objective_here": float(at["f"]),
                "max_violation_here": float(violation),
                "warm_ipopt_status": stats["return_status"],
                "warm_ipopt_iterations": stats["iter_count"],
                "warm_ipopt_objective": float(sol["f"]),
                "warm_ipopt_max_move_q_deg": float(np.degrees(np.max(np.abs(move[:, :5])))),
                "warm_ipopt_max_move_tau_Nm": float(np.max(np.abs(move[:, 15:]))),
            }
        )
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("-n", "--intervals", default="50", help="meshes, each solve from the last one's solution")
    ap.add_argument("--check", metavar="SOLUTION_JSON", help="evaluate a predyn solution here, then start IPOPT from it")
    args = ap.parse_args()
    inverse_dynamics, kin, n_clear = model()
    if args.check:
        check(args.check, inverse_dynamics, kin, n_clear)
        return
    start = None
    for n in [int(v) for v in args.intervals.split(",")]:
        t0 = time.perf_counter()
        solver, lo, hi, lbg, ubg, terms = build(n, inverse_dynamics, kin, n_clear)
        built = time.perf_counter() - t0
        guess = spec_guess(n, inverse_dynamics) if start is None else resample(start, n)
        x0 = np.clip(guess.ravel(), lo, hi)
        t1 = time.perf_counter()
        sol = solver(x0=x0, lbx=lo, ubx=hi, lbg=lbg, ubg=ubg)
        solved = time.perf_counter() - t1
        stats = solver.stats()
        x = np.array(sol["x"]).ravel()
        ankle, reg = (float(v) for v in terms(x))
        print(
            json.dumps(
                {
                    "intervals": n,
                    "start": "spec guess" if start is None else "previous solution",
                    "status": stats["return_status"],
                    "iterations": stats["iter_count"],
                    "objective": float(sol["f"]),
                    "ankle": ankle,
                    "regulariser": reg,
                    "build_s": round(built, 3),
                    "solve_s": round(solved, 3),
                    "total_s": round(built + solved, 3),
                }
            ),
            flush=True,
        )
        start = x.reshape(-1, 20)


if __name__ == "__main__":
    main()
