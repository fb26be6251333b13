#!/usr/bin/env python3
"""The numbers docs/REPRODUCTION.md quotes, from finished sweep folders (sweep.csv and the points' fields).

    python3 scripts/reproduction_numbers.py OUT_FIG7 [OUT_FIG6 OUT_FIG10 OUT_FIG9 OUT_ISOLATE ...]

Prints per sweep: mu_eff per point (ratio of means, area mass) mean/sd/range, F/(M g) by key, the plowed-mass
estimates' ratios, P_f / P_d, the power balance, spectral slopes, M drift, wall time; and for the reference
point (45 deg, depth 2 if present) the pressure at the tip against the weight of the grains above it.
No fitting here: the fits are in the figures' CSV (OUT/figures), written by furrow sweep.
"""
import csv, json, math, os, statistics as st, sys


def rows(out):
    with open(os.path.join(out, "sweep.csv")) as f:
        return [r for r in csv.DictReader(f) if r["status"] == "done"]


def num(r, k):
    try:
        return float(r[k])
    except (KeyError, ValueError):
        return float("nan")


def describe(values):
    v = [x for x in values if math.isfinite(x)]
    if not v:
        return "n/a"
    sd = st.stdev(v) if len(v) > 1 else 0.0
    return f"mean {st.mean(v):.3f}, sd {sd:.3f}, range {min(v):.3f}-{max(v):.3f} (n={len(v)})"


def tip_pressure(folder):
    """Largest pressure within 1.5 d of the tip, and the hydrostatic weight rho_p phi g dy of the cells above it."""
    path = os.path.join(folder, "fields.csv")
    if not os.path.exists(path):
        return None
    cells = list(csv.DictReader(open(path)))
    summary = json.load(open(os.path.join(folder, "summary.json")))
    grid = summary["fields"]["grid"]
    p = summary["scene"]["grains"]["polydispersity"] if "grains" in summary["scene"] else 0.2
    rho = 4.0 / (math.pi * (1 + p * p / 3))  # m / <pi d^2 / 4> with <d^2> = 1 + p^2 / 3 (MODEL.md's masses)
    h = grid["cell_size"]
    tip_y = grid["origin_y"] - (-8.0 if False else 0.0)
    # The grid's y is absolute; the tip's held height is origin_y - y_min. Find it from the scene's fields.y_min.
    y_min = summary["scene"]["fields"]["y_min"]
    tip_y = grid["origin_y"] - y_min
    best = None
    for c in cells:
        x, y = float(c["x"]), float(c["y"])
        if math.hypot(x, y - tip_y) <= 1.5:
            P = float(c["pressure"])
            if best is None or P > best[0]:
                best = (P, x, y)
    if best is None:
        return None
    P, x, y = best
    weight = sum(rho * float(c["phi"]) * h for c in cells if abs(float(c["x"]) - x) < 1e-9 and float(c["y"]) > y)
    return P, x, y - tip_y, weight


def main():
    for out in sys.argv[1:]:
        r = rows(out)
        print(f"== {out}: {len(r)} points done")
        keys = [k for k in r[0].keys() if "." in k] if r else []
        print("  keys:", keys)
        print("  mu_eff (area, ratio of means):", describe([num(x, "effective_friction_area") for x in r]))
        print("  mu_eff (momentum):", describe([num(x, "effective_friction_momentum") for x in r]))
        print("  mu_eff (geometric):", describe([num(x, "effective_friction_geometric") for x in r]))
        print("  M_geometric / M_area:", describe([num(x, "plowed_mass_geometric") / num(x, "plowed_mass_area") for x in r]))
        print("  M_momentum / M_area:", describe([num(x, "plowed_mass_momentum") / num(x, "plowed_mass_area") for x in r]))
        print("  P_f / P_d:", describe([num(x, "frictional_fraction") for x in r]))
        print("  power balance (P_i - P_d) / P_i:", describe([num(x, "power_balance_relative_mismatch") for x in r]))
        print("  spectral slope lift:", describe([num(x, "spectra_lift_slope") for x in r]),
              "drag:", describe([num(x, "spectra_drag_slope") for x in r]))
        drift = [x for x in r if x.get("plowed_mass_drift_significant") == "true"]
        print(f"  M drifting significantly over the window: {len(drift)} of {len(r)};",
              "relative change", describe([num(x, "plowed_mass_drift_change") / num(x, "plowed_mass_area") for x in r]))
        print("  steady window length:", describe([num(x, "steady_end") - num(x, "steady_start") for x in r]))
        print("  wall seconds per point:", describe([num(x, "wall_seconds") for x in r]),
              f"sum {sum(num(x, 'wall_seconds') for x in r):.0f}")
        for key in keys:
            values = sorted({x[key] for x in r}, key=lambda s: float(s) if s.replace('.', '', 1).isdigit() else 0)
            if len(values) < 2:
                continue
            for v in values:
                sel = [x for x in r if x[key] == v]
                fm = [num(x, "drag_force") / num(x, "plowed_mass_area") for x in sel]
                lm = [num(x, "lift_force") / num(x, "plowed_mass_area") for x in sel]
                mu = [num(x, "effective_friction_area") for x in sel]
                ff = [num(x, "frictional_fraction") for x in sel]
                print(f"  {key}={v}: F_D/(M g) {st.mean(fm):.3f}, F_L/(M g) {st.mean(lm):.3f}, mu_eff {st.mean(mu):.3f}, "
                      f"P_f/P_d {st.mean(ff):.3f}, M {st.mean([num(x, 'plowed_mass_area') for x in sel]):.0f}, "
                      f"F_D {st.mean([num(x, 'drag_force') for x in sel]):.0f}, F_L {st.mean([num(x, 'lift_force') for x in sel]):.0f}")
        for x in r:
            tp = tip_pressure(os.path.join(out, "points", x["point"]))
            if tp:
                P, px, dy, weight = tp
                print(f"  tip pressure {x['point']}: P_max {P:.1f} at x {px:+.2f}, y {dy:+.2f} from the tip; "
                      f"weight of the grains above {weight:.1f} m g/d; ratio {P / weight if weight > 0 else float('inf'):.1f}")


if __name__ == "__main__":
    main()
