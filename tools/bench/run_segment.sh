#!/usr/bin/env bash
# Fast-marching benchmark: myomesh's multi-seeded fast marching against ITK's
# FastMarchingImageFilter (one seed, the same speed image, the whole n^3 volume), and the
# three-class em-dyad recipe at --scale S with its peak memory. Prints a table.
# Usage: tools/bench/run_segment.sh [N=256] [S=4]
set -euo pipefail
cd "$(dirname "$0")/../.."
n=${1:-256}; scale=${2:-4}
build=${MYOMESH_BUILD_DIR:-build}
dpkg-query -W -f='${Status}' libinsighttoolkit5-dev 2>/dev/null | grep -q "install ok installed" || {
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends libinsighttoolkit5-dev >/dev/null; }
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target bench_segment -j "$(nproc)" >/dev/null
cmake -S tools/bench/peers -B "$build/peers" -DCMAKE_BUILD_TYPE=Release >/dev/null 2>&1
cmake --build "$build/peers" -j "$(nproc)" >/dev/null
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
"$build/tools/bench_segment" --size "$n" --scale "$scale" --write-speed "$work/speed.raw" > "$work/myomesh.json"
"$build/peers/itk_peers" "$work/speed.mhd" 2 0 fast-marching > "$work/itk.json"
/usr/bin/python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
m = json.load(open(f"{w}/myomesh.json")); i = json.load(open(f"{w}/itk.json"))
n = m["one_seed_size"]
print(f"fast marching, one seed, {n}^3, speed image given")
print(f"  myomesh  {m['one_seed_seconds']:8.3f} s  ({m['one_seed_voxels_per_s'] / 1e6:.2f} Mvoxel/s)")
print(f"  ITK      {i['fast_marching_seconds']:8.3f} s  -> ITK / myomesh = {i['fast_marching_seconds'] / m['one_seed_seconds']:.2f}x")
print(f"em-dyad recipe at --scale {m['em_dyad_scale']}: {m['em_dyad_voxels']} voxels in {m['em_dyad_seconds']:.2f} s "
      f"({m['em_dyad_voxels_per_s'] / 1e6:.2f} Mvoxel/s), peak memory {m['em_dyad_peak_bytes_over_baseline'] / 2**20:.0f} MiB "
      f"({m['em_dyad_peak_bytes_over_baseline'] / m['em_dyad_input_grid_bytes']:.2f}x the input grid)")
PY
