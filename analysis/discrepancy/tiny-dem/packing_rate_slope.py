#!/usr/bin/env python3
"""The rate dependence the DEM has without any rate law, packing by packing.

Runs scenarios/ucs-small.toml (279 spheres) on each packing of the tiny twin (the study's two
and the truth's ten) at platen speeds 0.1-0.8 m/s, and prints sigma_c and the least-squares
slope d ln(sigma_c) / d ln(v). With --rate FORM=C it also runs the packing with a bond rate
law (FORM = log_linear | power) and prints the ratio to the run without.

Why: a study attributes the difference between its own packings' slope and the truth's to the
rate effect it names (README, "The recovered rate coefficient is low"). Standard library only;
needs a release build (cargo build --release). About 4 s a run on two cores.

    python3 analysis/discrepancy/tiny-dem/packing_rate_slope.py [--out DIR] [--rate power=0.12]
"""
import argparse
import json
import math
import pathlib
import re
import subprocess

REPO = pathlib.Path(__file__).resolve().parents[3]
PACKINGS = ["ucs-4x8mm", "ucs-4x8mm-seed2"] + [f"ucs-4x8mm-seed{i}" for i in range(3, 13)]
SPEEDS = [0.1, 0.2, 0.4, 0.8]


def scenario(packing, speed, rate=None):
    text = (REPO / "scenarios/ucs-small.toml").read_text()
    text = text.replace('"../rocks/packed/ucs-4x8mm/packing.csv"', f'"{REPO}/rocks/packed/{packing}/packing.csv"')
    text, n = re.subn(r"(?m)^platen_speed = .*$", f"platen_speed = {speed}", text)
    assert n == 1, "ucs-small.toml: expected one platen_speed line"
    if rate:
        form, c = rate
        law = f'rate_strength = {{ form = "{form}", coefficient = {c}, reference_rate = 50.0, filter_time = 1e-5 }}'
        text, n = re.subn(r"(?m)^(shear_strength = .*)$", r"\1\n" + law, text, count=1)
        assert n == 1, "ucs-small.toml: expected a shear_strength line in [[bond]]"
    return text


def ucs(out, name, text):
    d = out / name
    d.mkdir(parents=True, exist_ok=True)
    (d / "scenario.toml").write_text(text)
    subprocess.run([str(REPO / "target/release/bpm"), "run", str(d / "scenario.toml"), "--out", str(d / "run"), "--quiet"], check=True, capture_output=True)
    return json.loads((d / "run/summary.json").read_text())["ucs"]["ucs_pa"]


def slope(xs, ys):
    xm, ym = sum(xs) / len(xs), sum(ys) / len(ys)
    return sum((x - xm) * (y - ym) for x, y in zip(xs, ys)) / sum((x - xm) ** 2 for x in xs)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "runs/packing-rate-slope"))
    ap.add_argument("--rate", help="FORM=C: also run each packing with this bond rate law")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    rate = None
    if a.rate:
        form, c = a.rate.split("=")
        rate = (form, float(c))
    slopes = []
    for p in PACKINGS:
        sc = [ucs(out, f"{p}-{v}", scenario(p, v)) for v in SPEEDS]
        b = slope([math.log(v) for v in SPEEDS], [math.log(s) for s in sc])
        slopes.append(b)
        line = f"{p:18s} sigma_c/MPa {' '.join(f'{s / 1e6:5.1f}' for s in sc)}  slope {b:+.4f}"
        if rate:
            rr = [ucs(out, f"{p}-{v}-{rate[0]}", scenario(p, v, rate)) / s for v, s in zip(SPEEDS, sc)]
            line += f"  with {rate[0]} {rate[1]}: ratio {' '.join(f'{r:.3f}' for r in rr)}"
        print(line, flush=True)
    study, truth = slopes[:2], slopes[2:]
    sd = math.sqrt(sum((s - sum(truth) / len(truth)) ** 2 for s in truth) / (len(truth) - 1))
    print(f"study packings: mean slope {sum(study) / 2:+.4f}; truth packings: mean {sum(truth) / len(truth):+.4f}, sd {sd:.4f}")


if __name__ == "__main__":
    main()
