"""Resolution study of the B90 product (issue 14 part 1): the same six lab-sized rocks packed
at three fraction sizes (scenarios/b90-resolution-r070 / r050 / r035.toml), compared on what
was discharged by a common time (the shortest run's end, or --time), and on the whole batch
at the end of the runs (discharged + still in the chamber: how far breakage went under the
same loading). Per run: fraction spheres per rock, discharged share of the feed, the
liberated share (single fraction spheres, below the resolvable size), P80 of the surviving
clusters ≥ 0.5 mm (seed 004's convention) and P80 with liberated spheres as fines — by the
crusher's sieve rule (√2 classes from 1 mm, intermediate extent, mass-weighted, log
interpolation). Runs with a steady window in their summary (the regulated-feed form of the
scenarios since 2026-12-25) get a third table: the window's means, its product's P80 and the
liberated share of what left during it.
Usage: python3 analysis/b90-feed/resolution.py RUN_DIR... [--time T]"""
import csv, json, math, sys

args = [a for a in sys.argv[1:] if not a.startswith("--")]
t_cut = float(sys.argv[sys.argv.index("--time") + 1]) if "--time" in sys.argv else None
if t_cut is not None:
    args.remove(str(sys.argv[sys.argv.index("--time") + 1]))
runs = []
for d in args:
    s = json.load(open(f"{d}/summary.json"))
    rows = list(csv.DictReader(open(f"{d}/discharge.csv")))
    runs.append((d, s, rows))
t_end = t_cut if t_cut is not None else min(r[1]["simulated_time"] for r in runs)


def p80(items):
    items = [(s, m) for s, m in items]
    tot = sum(m for _, m in items)
    if tot <= 0:
        return None
    upper = max([s for s, _ in items] + [1e-3])
    sieves = [1e-3 * math.sqrt(2) ** k for k in range(-2, 40) if 1e-3 * math.sqrt(2) ** k >= 0.5e-3 * (1 - 1e-9)]
    sieves = [s for s in sieves if s <= upper * math.sqrt(2) * 1.0000001]
    pas = [100 * sum(m for x, m in items if x < s) / tot for s in sieves]
    for k in range(1, len(sieves)):
        if pas[k - 1] < 80 <= pas[k]:
            f = (80 - pas[k - 1]) / (pas[k] - pas[k - 1])
            return 1e3 * math.exp(math.log(sieves[k - 1]) + f * math.log(sieves[k] / sieves[k - 1]))
    return None


print(f"product discharged by t = {t_end:.3f} s\n")
print("| run | spheres per rock | fraction diameters mm | k_ms | discharged % of feed | liberated % of product | P80 clusters ≥ 0.5 mm | P80 (liberated as fines) | clusters |")
print("|---|---|---|---|---|---|---|---|---|")
for d, s, rows in runs:
    c = s["crusher"]
    fs = c["fraction_spheres"]
    feed = c["feed_mass_kg"]["section"]
    prod = [r for r in rows if float(r["time"]) <= t_end and r["material"] == "granite"]
    mass = sum(float(r["mass"]) for r in prod)
    lib = sum(float(r["mass"]) for r in prod if int(r["fractions"]) == 1)
    clusters = [(float(r["extent_2"]), float(r["mass"])) for r in prod if int(r["fractions"]) > 1]
    clusters_cut = [x for x in clusters if x[0] >= 0.5e-3]
    everything = clusters + [(0.0, lib)]
    fmt = lambda v: "–" if v is None else f"{v:.2f} mm"
    print(f"| {d.rstrip('/').split('/')[-1]} | {fs['spheres_per_rock']:.0f} | {fs['smallest_diameter_mm']:.2f}–{fs['largest_diameter_mm']:.2f} | {fs['k_ms']:.2f} | "
          f"{100 * mass / feed:.1f} | {100 * lib / mass if mass else 0:.0f} | {fmt(p80(clusters_cut))} | {fmt(p80(everything))} | {len(clusters)} |")

print("\nwhole batch at the end of each run (discharged + in the chamber)\n")
print("| run | simulated s | clusters | liberated % | P80 clusters ≥ 0.5 mm | P80 (liberated as fines) | largest piece, % of feed |")
print("|---|---|---|---|---|---|---|")
for d, s, rows in runs:
    c = s["crusher"]
    feed = c["feed_mass_kg"]["section"]
    inside = [(float(r["extent_2"]), float(r["mass"])) for r in csv.DictReader(open(f"{d}/clusters.csv")) if int(r["fractions"]) > 1]
    out = [(float(r["extent_2"]), float(r["mass"])) for r in rows if int(r["fractions"]) > 1 and r["material"] == "granite"]
    clusters = inside + out
    lib = feed - sum(m for _, m in clusters)
    fmt = lambda v: "–" if v is None else f"{v:.2f} mm"
    print(f"| {d.rstrip('/').split('/')[-1]} | {s['simulated_time']:.3f} | {len(clusters)} | {100 * lib / feed:.1f} | {fmt(p80([x for x in clusters if x[0] >= 0.5e-3]))} | "
          f"{fmt(p80(clusters + [(0.0, lib)]))} | {100 * max(m for _, m in clusters) / feed:.1f} |")

steady = [(d, s, rows) for d, s, rows in runs if s["crusher"].get("steady")]
for d, s, rows in runs:
    ns = s["crusher"].get("not_steady")
    if ns and not s["crusher"].get("steady"):
        print(f"\n{d}: no steady window ({ns['cycles_available']} cycles; worst {ns['worst_signal']} drift {ns['worst_drift_percent']:.1f} %)")
if steady:
    print("\nsteady window (summary.json `steady`; mass flow and power full machine)\n")
    print("| run | window s (cycles) | mass flow kg/s corrected / spheres | Σ F·v W | J/kg | product clusters | P80 clusters ≥ 0.5 mm | liberated % of the window's product | wall of the last invocation |")
    print("|---|---|---|---|---|---|---|---|---|")
    for d, s, rows in steady:
        st = s["crusher"]["steady"]
        w = st["window"]
        prod = [r for r in rows if w["start_s"] <= float(r["time"]) <= w["end_s"] and r["material"] == "granite"]
        mass = sum(float(r["mass"]) for r in prod)
        lib = sum(float(r["mass"]) for r in prod if int(r["fractions"]) == 1)
        fmt = lambda v, f="{:.2f}": "–" if v is None else f.format(v)
        print(f"| {d.rstrip('/').split('/')[-1]} | {w['start_s']:.3f}–{w['end_s']:.3f} ({w['cycles']}) | "
              f"{st['mass_flow_kg_s']['full_machine']:.4f} / {st['mass_flow_spheres_kg_s']['full_machine']:.4f} | {st['power_fv_w']['full_machine']:.1f} | "
              f"{fmt(st.get('specific_energy_j_kg'), '{:.0f}')} | {st['product_clusters']} | {fmt(st.get('p80_clusters_exact_mm'))} mm | "
              f"{100 * lib / mass if mass else 0:.0f} | {s['wall_time_s'] / 60:.0f} min{' (resumed)' if s.get('resumed_from_step') else ''} |")
