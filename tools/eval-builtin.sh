#!/usr/bin/env bash
# The `ibr eval` table of docs/benchmarks.md: built-in scenes exported to another tool's
# format, imported back with the standard split, given depth maps, and scored.
#   tools/eval-builtin.sh [OUT_DIR] [IBR]   (defaults: out/eval, build/tools/ibr)
# Each scene's table is OUT_DIR/eval-<scene>/eval.md.
set -euo pipefail
OUT=${1:-out/eval}
IBR=$(realpath "${2:-build/tools/ibr}")
mkdir -p "$OUT" && cd "$OUT"
methods=(--method auto --method epipolar --method nearest)
# object: as a NeRF synthetic scene (transforms_{train,test}.json).
"$IBR" scene synth --preset object --width 400 --height 400 --out object --force
"$IBR" scene export object --format nerf --out object-nerf --force
"$IBR" scene import object-nerf --split standard --out object-imp --force
# forward: as an LLFF scene (poses_bounds.npy; every 8th image held out on import).
"$IBR" scene synth --preset forward --width 504 --height 378 --out forward --force
"$IBR" scene export forward --format llff --out forward-llff --force
"$IBR" scene import forward-llff --split standard --out forward-imp --force
for scene in object-imp forward-imp; do
  "$IBR" scene depth "$scene"
  "$IBR" eval "$scene" "${methods[@]}" --out "eval-${scene%-imp}"
done
# corridor, orbit: their own targets, with the oracle (true depth) beside.
for scene in corridor orbit; do
  "$IBR" scene synth --preset "$scene" --out "$scene" --force
  "$IBR" scene depth "$scene"
  "$IBR" eval "$scene" "${methods[@]}" --method oracle --out "eval-$scene"
done
