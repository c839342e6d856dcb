#!/usr/bin/env bash
# Packs the lab-like B90 feed (issue 14 part 1): seed 004's two scanned-like shapes
# (rocks/rock-7mm-a.stl, rock-7mm-b.stl) scaled to sieve sizes spread over the lab's 5.6–8 mm
# class, with the 1.0/0.7 mm fraction spheres (radii 0.5/0.35 mm) of the "fine" packings.
# The sieve size is the packed rock's intermediate extent (the crusher's sieve rule); the
# scales are target / the shape's sieve size at scale 1 (5.465 mm for a, 4.594 mm for b).
# Also the resolution study's rocks (one size per shape) at three fraction sizes.
# Usage: bash analysis/b90-feed/pack.sh [path/to/bpm]   (reuses identical earlier packings)
set -euo pipefail
cd "$(dirname "$0")/../.."
B=${1:-target/release/bpm}
out=rocks/packed/lab-feed
pack() { # shape target_sieve_mm r_large r_small tag
  local scale
  scale=$(python3 -c "print(round($2 / {'a': 5.4649, 'b': 4.5943}['$1'], 4))")
  "$B" pack "rocks/rock-7mm-$1.stl" --scale "$scale" --radius-large-mm "$3" --radius-small-mm "$4" --out "$out/$1-$2mm-$5"
}
# The feed (F80 7.70 mm by the sieve rule with the counts in scenarios/b90-10hz.toml).
for t in 6.0 6.9 7.7 8.5; do pack a "$t" 0.5 0.35 r050; done
for t in 6.3 7.3; do pack b "$t" 0.5 0.35 r050; done
# Resolution study (scenarios/b90-resolution-*.toml): one size per shape, three fraction sizes.
for r in "0.7 0.5 r070" "0.35 0.25 r035"; do
  set -- $r
  pack a 7.7 "$1" "$2" "$3"
  pack b 7.3 "$1" "$2" "$3"
done
