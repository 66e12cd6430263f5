#!/usr/bin/env bash
# Pre-processing benchmark, myomesh beside its peers, in one run on one 256^3 volume:
# ITK's BilateralImageFilter and CurvatureAnisotropicDiffusionImageFilter, scikit-image's
# equalize_adapthist. Installs the peers (Debian packages) if missing. Prints a table.
# Usage: tools/bench/run_preprocess.sh [N=256]
set -euo pipefail
cd "$(dirname "$0")/../.."
n=${1:-256}
build=${MYOMESH_BUILD_DIR:-build}
peers=(libinsighttoolkit5-dev python3-skimage)
missing=()
for p in "${peers[@]}"; do dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p"); done
if ((${#missing[@]})); then
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target bench_preprocess -j "$(nproc)" >/dev/null
cmake -S tools/bench/peers -B "$build/peers" -DCMAKE_BUILD_TYPE=Release >/dev/null 2>&1
cmake --build "$build/peers" -j "$(nproc)" >/dev/null

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/tools/bench_preprocess" --size "$n" --write-raw "$work/volume.raw" > "$work/myomesh.json"
"$build/peers/itk_peers" "$work/volume.mhd" 2 5 > "$work/itk.json"
/usr/bin/python3 tools/bench/peers/skimage_clahe.py "$work/volume.raw" "$n" > "$work/skimage.json"
/usr/bin/python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
m = json.load(open(f"{w}/myomesh.json")); i = json.load(open(f"{w}/itk.json")); s = json.load(open(f"{w}/skimage.json"))
n = m["size"]
print(f"pre-processing on one {n}^3 float volume (2 threads unless stated)")
print(f"{'filter':28} {'myomesh 1t s':>12} {'myomesh 2t s':>12} {'speed-up':>9} {'peer':>34} {'peer s':>9} {'peer/myomesh':>12}")
rows = [("bilateral (5^3 window)", "bilateral", "ITK BilateralImageFilter", i["bilateral_seconds"]),
        ("diffusion, per iteration", "diffusion_per_iteration", "ITK CurvatureAnisotropicDiffusion", i["diffusion_seconds_per_iteration"]),
        ("contrast enhancement", "enhance", "skimage equalize_adapthist (1t)", s["clahe_seconds"])]
for label, key, peer, ps in rows:
    r = m[key]
    print(f"{label:28} {r['seconds_1t']:12.3f} {r['seconds_2t']:12.3f} {r['speedup_2t']:8.2f}x {peer:>34} {ps:9.3f} {ps / r['seconds_2t']:11.1f}x")
print()
print(f"STREAM-like copy: {m['copy_bandwidth_bytes_per_s'] / 1e9:.2f} GB/s = {m['copy_voxels_per_s'] / 1e6:.0f} Mvoxel/s")
for label, key, _, _ in rows:
    r = m[key]
    print(f"{label:28} {r['voxels_per_s_2t'] / 1e6:8.1f} Mvoxel/s ({100 * r['fraction_of_copy_rate_2t']:.1f}% of the copy rate), "
          f"peak memory {r['peak_over_input_2t']:.2f}x the input grid")
PY
