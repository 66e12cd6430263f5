#!/usr/bin/env bash
# One TetGen run against slabs: `myomesh tetmesh SURFACE --slabs N` with the lm-network
# preset's switches for each N, one after another, as a table (the docs/tetmesh.md table).
#   tools/bench/run_slabs.sh SURFACE [N...]      (default N: 1 2 4 8)
# SURFACE: a closed network surface, e.g. the preset's network.off of
#   myomesh phantom lm --dims 358,181,85 -o lm && myomesh run --preset lm-network lm/image.tif -o run
# Environment: MYOMESH (default build/tools/myomesh).
set -euo pipefail

surface=${1:?usage: tools/bench/run_slabs.sh SURFACE [N...]}
shift
counts=("$@")
((${#counts[@]})) || counts=(1 2 4 8)
myomesh=${MYOMESH:-build/tools/myomesh}
python=${PYTHON:-python3}
[ -x "$myomesh" ] || { echo "run_slabs.sh: $myomesh not found (build the myomesh target)" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "| --slabs | tetrahedra | dihedral angles | below 10 degrees (before / after smoothing) | meshing s | total s | peak |"
echo "|---|---|---|---|---|---|---|"
for n in "${counts[@]}"; do
    /usr/bin/time -f "%e %M" -o "$work/time" "$myomesh" tetmesh "$surface" -o "$work/mesh.vtu" --bound-sphere 1.5 --hole 1 \
        --preserve-surface --min-dihedral 10 --slabs "$n" --json --quiet >"$work/report.json"
    "$python" - "$n" "$work/report.json" "$work/time" <<'EOF'
import json, sys
n, report, timing = sys.argv[1], json.load(open(sys.argv[2])), open(sys.argv[3]).read().split()
s = report["smoothing"]
print(f"| {n} | {report['tetrahedra']} | {report['min_dihedral_deg']:.2f}-{report['max_dihedral_deg']:.1f} | "
      f"{s['below_before']} / {s['remaining_below']} | {report['seconds']:.2f} | {float(timing[0]):.2f} | {int(timing[1]) / 1024:.0f} MiB |")
EOF
done
