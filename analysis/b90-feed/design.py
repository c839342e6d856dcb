"""Chooses the counts of the lab-like feed's rocks (analysis/b90-feed/pack.sh) so that the feed
F80 by the crusher's sieve rule (√2 classes from 1 mm, intermediate extent, mass-weighted, log
interpolation; src/crusher/mod.rs feed_f80) is seed 004's 7.70 mm. With the density correction a
rock weighs its mesh volume × ρ, so the weights are the packings' mesh volumes. Prints the best
count sets (at most 4 of each rock per 'unit' of feed); the scenarios use the first.
Usage: python3 analysis/b90-feed/design.py"""
import itertools, json, math, pathlib

root = pathlib.Path(__file__).resolve().parents[2] / "rocks/packed/lab-feed"
rocks = ["a-6.0mm", "a-6.9mm", "a-7.7mm", "a-8.5mm", "b-6.3mm", "b-7.3mm"]
info = [json.loads((root / f"{r}-r050/summary.json").read_text()) for r in rocks]
size = [i["extents_mm"][1] for i in info]
mass = [i["mesh_volume_mm3"] for i in info]
sieves = [math.sqrt(2) ** k for k in range(-2, 9)]


def f80(counts):
    tot = sum(n * m for n, m in zip(counts, mass))
    pas = [100 * sum(n * m for n, m, s in zip(counts, mass, size) if s < x) / tot for x in sieves]
    for k in range(1, len(sieves)):
        if pas[k - 1] < 80 <= pas[k]:
            f = (80 - pas[k - 1]) / (pas[k] - pas[k - 1])
            return math.exp(math.log(sieves[k - 1]) + f * math.log(sieves[k] / sieves[k - 1]))


best = sorted((abs(f80(c) - 7.697), f80(c), c) for c in itertools.product(range(1, 5), repeat=len(rocks)))
for r, s, i in zip(rocks, size, info):
    print(f"{r}: sieve size {s:.2f} mm, {i['spheres']} spheres, mesh volume {i['mesh_volume_mm3']:.1f} mm³, φ {i['solid_fraction']:.3f}")
for _, f, c in best[:8]:
    print(f"counts {c}: F80 {f:.3f} mm, {sum(c)} rocks, {sum(n * i['spheres'] for n, i in zip(c, info)) / sum(c):.0f} spheres per rock")
