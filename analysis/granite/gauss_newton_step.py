#!/usr/bin/env python3
"""One Gauss–Newton step of a bond calibration from the elasticities a `bpm calibrate` report
prints (d ln property / d ln parameter at its result) and the properties measured at that
result on a larger set of packings: solves  E · Δln p = ln(target / measured)  for the five
free parameters (square system; a property left out of --measured is held, Δ = 0) and prints
the new set. Standard library only.

With --from SET.toml the step starts from that bond set (its [bond] table) instead of the
report's result, with the report's elasticities (then --measured is at that set).

Used for the granite's fifth stage (calibration/granite-fj-20.toml):
  python3 analysis/granite/gauss_newton_step.py calibration/out/granite-fj-nu/report.md \
      --measured tensile_strength=10.13e6 ucs=198.6e6 youngs_modulus=66.06e9 poisson_ratio=0.2936
and its sixth (calibration/granite-fj-split.toml: σt read at the split):
  python3 analysis/granite/gauss_newton_step.py calibration/out/granite-fj-nu/report.md \
      --from scenarios/bonds/granite-flat-joint-stage5.toml \
      --measured tensile_strength=7.591e6 ucs=200.5e6 youngs_modulus=69.5e9 poisson_ratio=0.261
"""
import argparse
import math
import re
import tomllib

TARGETS = {"tensile_strength": 9.3e6, "ucs": 200.0e6, "youngs_modulus": 69.0e9, "poisson_ratio": 0.26, "hoek_brown_mi": 28.0}


def read_report(path):
    text = open(path, encoding="utf-8").read()
    # Parameter table: | name | bounds | calibrated |
    params = {}
    for m in re.finditer(r"^\| (bond\.[a-z_]+) \| [^|]+ \| ([0-9.eE+-]+) \|$", text, re.M):
        params[m.group(1)] = float(m.group(2))
    # Elasticity table after "Elasticities".
    block = text.split("Elasticities", 1)[1]
    lines = [line for line in block.splitlines() if line.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")][1:]
    rows = {}
    for line in lines[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[0] in TARGETS:
            rows[cells[0]] = [float(c) for c in cells[1:]]
    return params, header, rows


def read_set(path):
    """A bond set's [bond] table as the report's parameters (k̄s/k̄n and c/σc as ratios)."""
    with open(path, "rb") as f:
        bond = tomllib.load(f).get("bond")
    keys = ["normal_stiffness", "shear_stiffness", "tensile_strength", "shear_strength", "friction_angle"]
    if bond is None or any(k not in bond for k in keys):
        raise SystemExit(f"--from {path}: needs a [bond] table with {', '.join(keys)}")
    return {
        "bond.normal_stiffness": bond["normal_stiffness"],
        "bond.stiffness_ratio": bond["shear_stiffness"] / bond["normal_stiffness"],
        "bond.tensile_strength": bond["tensile_strength"],
        "bond.strength_ratio": bond["shear_strength"] / bond["tensile_strength"],
        "bond.friction_angle": bond["friction_angle"],
    }


def solve(a, b):
    n = len(a)
    m = [row[:] + [v] for row, v in zip(a, b)]
    for i in range(n):
        p = max(range(i, n), key=lambda r: abs(m[r][i]))
        m[i], m[p] = m[p], m[i]
        for r in range(n):
            if r != i:
                f = m[r][i] / m[i][i]
                m[r] = [x - f * y for x, y in zip(m[r], m[i])]
    return [m[i][n] / m[i][i] for i in range(n)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("report")
    ap.add_argument("--measured", nargs="+", required=True, help="property=value at the starting set, on the packings the step is for")
    ap.add_argument("--from", dest="start", help="a bond set (TOML with [bond]) to step from instead of the report's result")
    args = ap.parse_args()
    params, names, rows = read_report(args.report)
    if args.start:
        start = read_set(args.start)
        missing = [n for n in names if n not in start]
        if missing:
            raise SystemExit(f"--from {args.start}: the report's parameters {', '.join(missing)} are not in a bond set")
        params = {n: start[n] for n in names}
    measured = dict((k, float(v)) for k, v in (s.split("=") for s in args.measured))
    props = list(rows)
    unknown = sorted(set(measured) - set(props))
    if unknown:
        raise SystemExit(f"--measured: {', '.join(unknown)} not in the report's elasticity table (it has {', '.join(props)})")
    if len(props) != len(names) or any(len(rows[p]) != len(names) for p in props):
        raise SystemExit(f"the elasticity table is {len(props)} properties × {len(names)} parameters: one step needs it square")
    a = [rows[p] for p in props]
    b = [math.log(TARGETS[p] / measured[p]) if p in measured else 0.0 for p in props]
    step = solve(a, b)
    print("property        Δln wanted   Δln predicted")
    for p, row, want in zip(props, a, b):
        print(f"{p:16s} {want:+.4f}      {sum(e * s for e, s in zip(row, step)):+.4f}")
    print("\nparameter                 start             Δln      new")
    new = {}
    for n, s in zip(names, step):
        new[n] = params[n] * math.exp(s)
        print(f"{n:25s} {params[n]:.6e}  {s:+.4f}  {new[n]:.6e}")
    kn, ratio, sc, cr = new["bond.normal_stiffness"], new["bond.stiffness_ratio"], new["bond.tensile_strength"], new["bond.strength_ratio"]
    print(f"\n[bond] normal_stiffness = {kn:.6e}, shear_stiffness = {kn * ratio:.6e}, tensile_strength = {sc:.6e}, shear_strength = {sc * cr:.6e}, friction_angle = {new['bond.friction_angle']:.4f}")


if __name__ == "__main__":
    main()
