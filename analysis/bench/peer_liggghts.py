#!/usr/bin/env python3
"""bpm against LIGGGHTS on the same settled bed, one after the other, on one core each.

    python3 analysis/bench/peer_liggghts.py [--particles 20000] [--steps 2000] [--bed bed.csv]

Settles the bed with `bpm bench granular --save-bed` unless --bed names one, writes it as a
LIGGGHTS data file, runs LIGGGHTS 3.8 (Debian package `liggghts`: `apt-get install -y liggghts`)
on the same problem as `bpm bench granular` (r = 1 mm, rho = 2650, E = 5e7 Pa, nu = 0.25,
e = 0.5, mu = 0.5, Hertz-Mindlin with tangential history, dt = 1e-5 s, gravity, floor and four
side planes of a 60 mm x 60 mm box, skin 0.2 mm, the same untimed relaxation steps), then
`bpm bench granular --input --threads 1 --json`, and prints both rates and their ratio.
Standard library only; bpm is the release binary of this checkout (built if missing).
"""
import argparse, csv, json, os, re, shutil, subprocess, sys, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BPM = os.path.join(ROOT, "target", "release", "bpm")
SIDE = 0.06

LIGGGHTS_INPUT = """atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
read_data {data}
neighbor 0.0002 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 5e7
fix m2 all property/global poissonsRatio peratomtype 0.25
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5
fix m4 all property/global coefficientFriction peratomtypepair 1 0.5
pair_style gran model hertz tangential history
pair_coeff * *
timestep 1e-5
fix floor all wall/gran model hertz tangential history primitive type 1 zplane 0.0
fix x0 all wall/gran model hertz tangential history primitive type 1 xplane 0.0
fix x1 all wall/gran model hertz tangential history primitive type 1 xplane {side}
fix y0 all wall/gran model hertz tangential history primitive type 1 yplane 0.0
fix y1 all wall/gran model hertz tangential history primitive type 1 yplane {side}
fix grav all gravity 9.81 vector 0.0 0.0 -1.0
fix integr all nve/sphere
thermo 1000
thermo_modify lost ignore norm no
run {relax}
run {steps}
"""


def write_data(bed_csv, out, density=2650.0):
    """Particle CSV (x, y, z, radius in m) to a LIGGGHTS granular data file."""
    rows = [(float(r["x"]), float(r["y"]), float(r["z"]), float(r["radius"])) for r in csv.DictReader(open(bed_csv))]
    top = max(z + r for _, _, z, r in rows) + 0.01
    with open(out, "w") as f:
        f.write(f"bed from {bed_csv}\n\n{len(rows)} atoms\n1 atom types\n\n")
        f.write(f"0.0 {SIDE} xlo xhi\n0.0 {SIDE} ylo yhi\n0.0 {top} zlo zhi\n\nAtoms\n\n")
        for k, (x, y, z, r) in enumerate(rows):
            f.write(f"{k + 1} 1 {2 * r} {density} {x:.9e} {y:.9e} {z:.9e}\n")
    return len(rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--particles", type=int, default=20000)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--relax", type=int, default=300)
    ap.add_argument("--bed", help="settled bed CSV (default: settle one with bpm and keep it in the work folder)")
    ap.add_argument("--work", help="folder for the bed, data file and logs (default: a temporary one)")
    a = ap.parse_args()
    lig = shutil.which("liggghts")
    if lig is None:
        sys.exit("liggghts not found: install the Debian package (apt-get install -y liggghts)")
    if not os.path.exists(BPM):
        subprocess.run(["cargo", "build", "--release"], cwd=ROOT, check=True)
    work = a.work or tempfile.mkdtemp(prefix="bpm-peer-")
    os.makedirs(work, exist_ok=True)
    bed = a.bed or os.path.join(work, f"bed{a.particles}.csv")
    if not os.path.exists(bed):
        print(f"settling a bed of {a.particles} spheres with bpm ...", flush=True)
        subprocess.run([BPM, "bench", "granular", "--particles", str(a.particles), "--steps", "1", "--save-bed", bed], check=True, stdout=subprocess.DEVNULL)
    data = os.path.join(work, "bed.data")
    n = write_data(bed, data)
    script = os.path.join(work, "bench.in")
    open(script, "w").write(LIGGGHTS_INPUT.format(data=data, side=SIDE, relax=a.relax, steps=a.steps))
    log = subprocess.run([lig, "-in", script, "-log", os.path.join(work, "log.liggghts")], cwd=work, capture_output=True, text=True)
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs", log.stdout)
    if log.returncode != 0 or len(loops) < 2:
        sys.exit(f"LIGGGHTS failed (exit {log.returncode}); see {work}/log.liggghts\n{log.stdout[-2000:]}{log.stderr[-2000:]}")
    lig_rate = n * a.steps / float(loops[-1][0])
    row = json.loads(subprocess.run([BPM, "bench", "granular", "--input", bed, "--steps", str(a.steps), "--relax", str(a.relax), "--threads", "1", "--json"], check=True, capture_output=True, text=True).stdout)
    bpm_rate = row["particle_steps_per_s"]
    print(f"bed: {bed} ({n} spheres, {a.steps} timed steps after {a.relax})")
    print(f"LIGGGHTS 1 core : {lig_rate:.4e} particle-steps/s")
    print(f"bpm 1 thread    : {bpm_rate:.4e} particle-steps/s (commit {row['commit']})")
    print(f"ratio bpm/LIGGGHTS: {bpm_rate / lig_rate:.2f}")


if __name__ == "__main__":
    main()
