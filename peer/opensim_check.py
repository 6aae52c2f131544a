"""OpenSim's own inverse dynamics on a motion predyn solved: the check of predyn's export and
of its recursive Newton-Euler by an independent multibody engine (Simbody).

    python peer/opensim_check.py DIR [--tol 1e-6]

DIR is what `predyn solve` wrote for a multibody problem: model.osim, states.sto,
accelerations.sto, torques.sto, positions.sto and solution.json. For every row (predyn's
collocation points) it sets OpenSim's coordinates and speeds from states.sto, runs
InverseDynamicsSolver with the accelerations of accelerations.sto, and compares the
generalised forces with predyn's joint moments (torques.sto). It also compares the total
mass, the centre of mass and the origin of every body (the wrist among them) with where
predyn puts them (positions.sto), and the exported states with solution.json. It prints
one line per check and exits 1 when any fails.
"""

import argparse
import json
import math
import os
import sys

import opensim as osim

# OpenSim would otherwise leave an opensim.log beside the model.
osim.Logger.removeFileSink()


def table(path):
    """An OpenSim TimeSeriesTable (OpenSim's own reader of the storage format)."""
    t = osim.TimeSeriesTable(path)
    labels = list(t.getColumnLabels())
    times = list(t.getIndependentColumn())
    rows = [[t.getRowAtIndex(i)[k] for k in range(len(labels))] for i in range(len(times))]
    return t, labels, times, rows


def mobility_order(model, state, coordinates):
    """For each coordinate, the index of its speed in the state's U (mobility order)."""
    order = []
    for c in coordinates:
        for other in coordinates:
            other.setSpeedValue(state, 0.0)
        c.setSpeedValue(state, 1.0)
        u = state.getU()
        hits = [i for i in range(u.size()) if u.get(i) == 1.0]
        if len(hits) != 1:
            raise SystemExit(f"coordinate {c.getName()}: no single mobility ({hits})")
        order.append(hits[0])
    return order


class Checks:
    def __init__(self):
        self.failed = []

    def report(self, name, error, tol, unit):
        ok = error <= tol
        print(f"  [{'PASS' if ok else 'FAIL'}] {name}: max error {error:.3e} {unit} (tolerance {tol:.0e})")
        if not ok:
            self.failed.append(name)


def draw(path, postures, version, frames=8):
    """The chain from the ground origin through every body origin, at `frames` instants
    (light = early, dark = late), as OpenSim computed them: an SVG with equal axes."""
    n = len(postures)
    picks = [postures[round(k * (n - 1) / (frames - 1))] for k in range(frames)]
    xs = [x for _, pts in picks for x, _ in pts]
    ys = [y for _, pts in picks for _, y in pts]
    pad, scale = 0.1, 300.0
    x0, y1 = min(xs) - pad, max(ys) + pad
    w = max((max(xs) + pad - x0) * scale, 420.0)
    h = (y1 - min(min(ys), 0.0) + pad) * scale + 30
    px = lambda x, y: f"{(x - x0) * scale:.1f},{(y1 - y) * scale + 30:.1f}"
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0f}" height="{h:.0f}">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="8" y="20" font-family="sans-serif" font-size="14">model.osim in the states '
           f'of states.sto, posed by OpenSim {version.split("-")[0]}</text>',
           f'<polyline points="{px(x0, 0)} {px(x0 + w / scale, 0)}" stroke="black" fill="none"/>']
    for k, (t, pts) in enumerate(picks):
        s = k / (frames - 1)
        c = tuple(round(a + s * (b - a)) for a, b in zip((150, 185, 235), (10, 25, 90)))
        color = f"rgb{c}"
        out.append(f'<polyline points="{" ".join(px(x, y) for x, y in pts)}" stroke="{color}" '
                   f'stroke-width="3" fill="none" stroke-linejoin="round"/>')
        out.append(f'<circle cx="{px(*pts[-1]).split(",")[0]}" cy="{px(*pts[-1]).split(",")[1]}" '
                   f'r="4" fill="{color}"><title>wrist, t = {t:.2f} s</title></circle>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--tol", type=float, default=1e-6, help="joint moments, N m")
    ap.add_argument("--figure", help="also draw the postures OpenSim puts the model in (SVG)")
    args = ap.parse_args()
    d = args.dir
    path = lambda f: os.path.join(d, f)

    model = osim.Model(path("model.osim"))
    state = model.initSystem()
    coords = [model.getCoordinateSet().get(i) for i in range(model.getCoordinateSet().getSize())]
    names = [c.getName() for c in coords]
    print(f"opensim {osim.GetVersion()}: {path('model.osim')}: {model.getBodySet().getSize()} bodies, "
          f"coordinates {', '.join(names)}")

    _, slabels, stimes, srows = table(path("states.sto"))
    _, alabels, atimes, arows = table(path("accelerations.sto"))
    _, tlabels, ttimes, trows = table(path("torques.sto"))
    ptable, plabels, ptimes, prows = table(path("positions.sto"))
    for what, times in [("accelerations", atimes), ("torques", ttimes), ("positions", ptimes)]:
        if times != stimes:
            raise SystemExit(f"{what}.sto has other times than states.sto")
    value_col, speed_col = [], []
    for c in coords:
        p = c.getAbsolutePathString()
        value_col.append(slabels.index(p + "/value"))
        speed_col.append(slabels.index(p + "/speed"))
    acc_col = [alabels.index(n) for n in names]
    tau_col = [tlabels.index(n + "_moment") for n in names]
    order = mobility_order(model, state, coords)

    checks = Checks()
    # The exported states are the solution's, as solution.json holds them.
    with open(path("solution.json")) as f:
        sol = json.load(f)
    export_err = 0.0
    for i, t in enumerate(stimes):
        export_err = max(export_err, abs(t - sol["time"][i]))
        for k in range(len(coords)):
            export_err = max(export_err, abs(srows[i][value_col[k]] - sol["states"][i][k]))
    if len(stimes) != len(sol["time"]):
        export_err = math.inf
    checks.report(f"states.sto against solution.json ({len(stimes)} instants)", export_err, 0.0, "")

    solver = osim.InverseDynamicsSolver(model)
    tau_err, tau_max = 0.0, 0.0
    worst = None
    pos_err, com_err = 0.0, 0.0
    bodies = [model.getBodySet().get(i) for i in range(model.getBodySet().getSize())]
    frame_bodies = [b for b in bodies if b.getName() + "_x" in plabels]
    postures = []
    for i, t in enumerate(stimes):
        state.setTime(t)
        for k, c in enumerate(coords):
            c.setValue(state, srows[i][value_col[k]], False)
            c.setSpeedValue(state, srows[i][speed_col[k]])
        model.realizeVelocity(state)
        udot = osim.Vector(state.getNU(), 0.0)
        for k in range(len(coords)):
            udot.set(order[k], arows[i][acc_col[k]])
        tau = solver.solve(state, udot)
        for k in range(len(coords)):
            e = abs(tau.get(order[k]) - trows[i][tau_col[k]])
            tau_max = max(tau_max, abs(tau.get(order[k])))
            if e > tau_err:
                tau_err, worst = e, (t, names[k])
        for b in frame_bodies:
            p = b.getPositionInGround(state)
            ex = abs(p.get(0) - prows[i][plabels.index(b.getName() + "_x")])
            ey = abs(p.get(1) - prows[i][plabels.index(b.getName() + "_y")])
            pos_err = max(pos_err, ex, ey)
        origins = [b.getPositionInGround(state) for b in frame_bodies]
        postures.append((t, [(0.0, 0.0)] + [(o.get(0), o.get(1)) for o in origins]))
        com = model.calcMassCenterPosition(state)
        com_err = max(com_err, abs(com.get(0) - prows[i][plabels.index("com_x")]),
                      abs(com.get(1) - prows[i][plabels.index("com_y")]))
    where = f", largest at t = {worst[0]:.4f} s, {worst[1]}" if worst else ""
    checks.report(f"joint moments, OpenSim's InverseDynamicsSolver against predyn's tau "
                  f"(|tau| up to {tau_max:.1f} N m{where})", tau_err, args.tol, "N m")
    total = float(ptable.getTableMetaDataAsString("total_mass"))
    checks.report(f"total mass ({model.getTotalMass(state):.4f} kg)",
                  abs(model.getTotalMass(state) - total), 1e-12, "kg")
    checks.report("centre of mass at every instant", com_err, 1e-9, "m")
    body_names = ", ".join(b.getName() for b in frame_bodies)
    checks.report(f"body origins at every instant ({body_names}; the last is the wrist)",
                  pos_err, 1e-9, "m")
    if len(frame_bodies) * 2 + 2 != len(plabels):
        print(f"  [FAIL] positions.sto has columns without an OpenSim body: {plabels}")
        checks.failed.append("positions columns")
    if args.figure:
        draw(args.figure, postures, osim.GetVersion())
        print(f"  postures as OpenSim poses them: {args.figure}")
    if checks.failed:
        print(f"opensim-check: {len(checks.failed)} check(s) failed: {', '.join(checks.failed)}")
        sys.exit(1)
    print("opensim-check: all checks passed")


if __name__ == "__main__":
    main()
