#!/usr/bin/env bash
# Pipeline benchmark: `myomesh run` with both presets on the phantoms, and on the paper's
# stack size when asked: em-dyad on the embedded EM phantom (101 x 91 x 51), lm-network on the
# LM phantom (153 x 102 x 51) and, with --paper-stack, on `phantom lm --dims 358,181,85`
# (the paper's 21.1 x 10.7 x 5.0 µm at 59 nm; several minutes). Prints, for each run, the
# wall time, the peak memory of the whole run (/usr/bin/time) and each stage's seconds, CPU seconds and
# peak memory (manifest.json), and the report's check against the phantom's truth.
# Usage: tools/bench/run_pipeline.sh [--paper-stack]   (MYOMESH_BUILD_JOBS: parallel build jobs)
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${MYOMESH_BUILD_DIR:-build}
paper=0
[ "${1:-}" = "--paper-stack" ] && paper=1
[ -x /usr/bin/time ] || { sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends time >/dev/null; }
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target myomesh -j "${MYOMESH_BUILD_JOBS:-$(nproc)}" >/dev/null
myomesh=$PWD/$build/tools/myomesh
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

"$myomesh" phantom lm --out "$work/lm" --quiet
runs=("em-dyad|$PWD/data/em-phantom/image.mrc|em" "lm-network|$work/lm/image.tif|lm")
if [ "$paper" = 1 ]; then
  "$myomesh" phantom lm --out "$work/lm-paper" --dims 358,181,85 --quiet
  runs+=("lm-network|$work/lm-paper/image.tif|lm-paper")
fi
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
for r in "${runs[@]}"; do
  IFS='|' read -r preset input name <<<"$r"
  /usr/bin/time -f "%e %M" -o "$work/$name.time" "$myomesh" run --preset "$preset" "$input" -o "$work/run-$name" --quiet >/dev/null
  /usr/bin/python3 - "$work" "$name" "$preset" <<'PY'
import json, sys
work, name, preset = sys.argv[1:4]
seconds, kib = open(f"{work}/{name}.time").read().split()
m = json.load(open(f"{work}/run-{name}/manifest.json"))
print(f"\n{preset} on {name}: {float(seconds):.2f} s, peak RSS of the run {int(kib) / 1024:.0f} MiB")
for s in m["stages"]:
    print(f"  {s['name']:18} {s.get('seconds', 0):8.2f} s {s.get('cpu_seconds', 0):8.2f} s CPU {s.get('peak_memory_mib', 0):8.0f} MiB")
k = m.get("key_numbers", {})
t = k.get("tetrahedral", {})
if t:
    print(f"  tetrahedra {t.get('tetrahedra')}, dihedral angles {t.get('min_dihedral_deg', 0):.2f} to {t.get('max_dihedral_deg', 0):.1f} deg")
for cls, v in k.get("against_truth", {}).items():
    if isinstance(v, dict) and "mesh_vs_truth_percent" in v:
        print(f"  {cls}: voxels {v.get('voxel_vs_truth_percent', float('nan')):+.2f} %, mesh {v['mesh_vs_truth_percent']:+.2f} % vs truth")
length = k.get("against_truth", {}).get("total_length_nm")
if isinstance(length, dict):
    print(f"  total network length {length.get('difference_percent', float('nan')):+.2f} % vs truth")
thick = k.get("jsr_thickness_nm")
if isinstance(thick, dict):
    print("  jSR thickness " + ", ".join(f"{a} {b:.2f} nm" for a, b in thick.items() if isinstance(b, (int, float))))
PY
done
