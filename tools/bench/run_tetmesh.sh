#!/usr/bin/env bash
# Speed of `myomesh tetmesh` against the `tetgen` program with the same switches on the
# same piecewise linear complex (a torus in a bounding sphere), in one run.
#   tools/bench/run_tetmesh.sh [BUILD_DIR] [REPEATS]
# Environment: MYOMESH (default BUILD_DIR/tools/myomesh), TETGEN (default tetgen),
# MAJOR MINOR (torus segments, default 160 80), MAX_VOLUME (nm^3, default 2e5),
# MIN_DIHEDRAL (default 12).
# Rows: "tetgen core" is TetGen's work alone: our forked child (TetGen, result through a
# pipe) against the program with -NEF (no output files); "whole run" is reading, checks,
# meshing and writing .node/.ele/.face against the program writing the same set. Both do the
# same work: myomesh runs with --no-smoothing (the program has no sliver-smoothing pass).
set -euo pipefail

build=${1:-build}
repeats=${2:-3}
myomesh=${MYOMESH:-$build/tools/myomesh}
tetgen=${TETGEN:-tetgen}
major=${MAJOR:-160}
minor=${MINOR:-80}
max_volume=${MAX_VOLUME:-2e5}
min_dihedral=${MIN_DIHEDRAL:-12}
python=${PYTHON:-python3}

[ -x "$myomesh" ] || { echo "run_tetmesh.sh: $myomesh not found (build the myomesh target)" >&2; exit 1; }
command -v "$tetgen" >/dev/null || { echo "run_tetmesh.sh: $tetgen not found" >&2; exit 1; }

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# The torus (R 1000 nm, r 300 nm) as OFF, triangles counter-clockwise from outside.
"$python" - "$work/torus.off" "$major" "$minor" <<'EOF'
import math, sys
path, nu, nv = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
R, r = 1000.0, 300.0
with open(path, "w") as f:
    f.write(f"OFF\n{nu * nv} {2 * nu * nv} 0\n")
    for i in range(nu):
        u = 2 * math.pi * i / nu
        for j in range(nv):
            v = 2 * math.pi * j / nv
            f.write(f"{(R + r * math.cos(v)) * math.cos(u):.17g} {(R + r * math.cos(v)) * math.sin(u):.17g} {r * math.sin(v):.17g}\n")
    for i in range(nu):
        for j in range(nv):
            a, b = i * nv + j, ((i + 1) % nu) * nv + j
            c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
            f.write(f"3 {a} {b} {c}\n3 {a} {c} {d}\n")
EOF

now() { date +%s.%N; }
best() { sort -g | head -1; }

ours_core=() ours_whole=() theirs_core=() theirs_whole=()
for ((k = 0; k < repeats; ++k)); do
    t0=$(now)
    "$myomesh" tetmesh "$work/torus.off" -o "$work/ours.node" --bound-sphere 2 --bound-subdivisions 4 \
        --max-volume "$max_volume" --min-dihedral "$min_dihedral" --no-smoothing --write-poly "$work/plc.poly" --json --quiet >"$work/ours.json"
    t1=$(now)
    ours_whole+=("$(echo "$t1 - $t0" | bc -l)")
    ours_core+=("$("$python" -c 'import json,sys; print(json.load(open(sys.argv[1]))["seconds"])' "$work/ours.json")")
    switches=$("$python" -c 'import json,sys; print(json.load(open(sys.argv[1]))["switches"])' "$work/ours.json")

    t0=$(now)
    "$tetgen" "-${switches}NEF" "$work/plc.poly" >/dev/null
    t1=$(now)
    theirs_core+=("$(echo "$t1 - $t0" | bc -l)")
    t0=$(now)
    "$tetgen" "-${switches}" "$work/plc.poly" >/dev/null
    t1=$(now)
    theirs_whole+=("$(echo "$t1 - $t0" | bc -l)")
done

tets=$("$python" -c 'import json,sys; print(json.load(open(sys.argv[1]))["tetrahedra"])' "$work/ours.json")
theirs_tets=$(head -c 4096 "$work/plc.1.ele" | grep -v '^#' | head -1 | awk '{print $1}')
oc=$(printf '%s\n' "${ours_core[@]}" | best)
ow=$(printf '%s\n' "${ours_whole[@]}" | best)
tc=$(printf '%s\n' "${theirs_core[@]}" | best)
tw=$(printf '%s\n' "${theirs_whole[@]}" | best)

echo "torus ${major}x${minor} ($((2 * major * minor)) triangles) in a sphere; switches -$switches; best of $repeats"
echo "tetrahedra: ours $tets, tetgen program $theirs_tets"
printf '%-12s %12s %12s %8s %14s %14s\n' "" "myomesh s" "tetgen s" "ratio" "ours tets/s" "tetgen tets/s"
for row in "tetgen core:$oc:$tc" "whole run:$ow:$tw"; do
    IFS=: read -r name o t <<<"$row"
    printf '%-12s %12.3f %12.3f %8.3f %14.0f %14.0f\n' "$name" "$o" "$t" "$(echo "$o / $t" | bc -l)" \
        "$(echo "$tets / $o" | bc -l)" "$(echo "$theirs_tets / $t" | bc -l)"
done
