"""Progress of a crusher run, finished or still running (issue 14: is the chamber steady yet?).
Reads RUN_DIR/crusher.csv (flushed at every checkpoint) and RUN_DIR/scenario.toml, and prints
means over blocks of eccentric cycles after the release: the chamber's feed at the block's end
(section), mass flow from the discharged mass (first to last row of the block), Σ F·v and
radial-torque power, full machine (× 360 / section angle), and the rocks fed so far. The
summary's steady window (crusher/steady.rs) is the judge at the end; this is for watching.
Usage: python3 analysis/b90-feed/progress.py RUN_DIR [--cycles K]   (K cycles a block, default 2)"""
import csv, sys, tomllib

run = sys.argv[1]
k = int(sys.argv[sys.argv.index("--cycles") + 1]) if "--cycles" in sys.argv else 2
scn = tomllib.load(open(f"{run}/scenario.toml", "rb"))
cr = scn["crusher"]
cycle = 1.0 / cr["eccentric_speed_hz"]
release = cr["feed"].get("release_time", 0.0)
full = 360.0 / cr.get("section_angle_deg", 360.0)
rows = list(csv.DictReader(open(f"{run}/crusher.csv")))
t_last = float(rows[-1]["time"])
print(f"{run}: t = {t_last:.4f} s, {cycle * 1e3:.0f} ms cycles, full machine = section × {full:g}\n")
print("| cycles (s) | chamber g (section) | mass flow kg/s | Σ F·v W | radial-torque W | rocks fed |")
print("|---|---|---|---|---|---|")
start = release
while start + k * cycle <= t_last + 1e-12:
    end = start + k * cycle
    block = [r for r in rows if start <= float(r["time"]) < end]
    if len(block) >= 2:
        dt = float(block[-1]["time"]) - float(block[0]["time"])
        flow = (float(block[-1]["discharged_mass"]) - float(block[0]["discharged_mass"])) / dt * full
        mean = lambda key: sum(float(r[key]) for r in block) / len(block) * full
        print(f"| {start:.3f}–{end:.3f} | {1e3 * float(block[-1]['chamber_mass']):.1f} | {flow:.4f} | {mean('power_fv_section'):.0f} | "
              f"{mean('power_radial_section'):.0f} | {block[-1]['rocks_fed']} |")
    start = end
