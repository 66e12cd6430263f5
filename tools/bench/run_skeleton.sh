#!/usr/bin/env bash
# Skeleton benchmark: the whole `myomesh skeleton` command (read, thinning, Betti numbers of
# mask and skeleton, graph and statistics, write) against scikit-image's skeletonize_3d
# (Debian's python3-skimage, /usr/bin/python3) on the same masks: the 256^3 random-tube mask
# of the test Thinning.RandomTubes256, and the yeast stack's lm-network segmentation (label 2;
# skipped when ../shared/data/lm/yeast-mito-01.tif is absent). Each side runs RUNS times
# (default 3) and the best is shown; peak memory is the process's maximum RSS
# (/usr/bin/time -v). Prints one table.
# Usage: tools/bench/run_skeleton.sh [RUNS=3]   (MYOMESH_BUILD_JOBS: parallel build jobs)
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-3}
build=${MYOMESH_BUILD_DIR:-build}
yeast=../shared/data/lm/yeast-mito-01.tif
/usr/bin/python3 -c "import skimage" 2>/dev/null || {
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends python3-skimage time >/dev/null; }
[ -x /usr/bin/time ] || { sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends time >/dev/null; }
[ -f "$build/CMakeCache.txt" ] || cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target myomesh test_skeleton -j "${MYOMESH_BUILD_JOBS:-$(nproc)}" >/dev/null
myomesh=$PWD/$build/tools/myomesh
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

# The masks, and raw copies for scikit-image.
MYOMESH_TUBES256_OUT="$work/tubes.vdb" "$build/tests/test_skeleton" --gtest_also_run_disabled_tests \
  --gtest_filter=Thinning.DISABLED_RandomTubes256 >/dev/null
"$myomesh" convert "$work/tubes.vdb" "$work/tubes.raw" --quiet
cases="tubes"
if [ -f "$yeast" ]; then
  "$myomesh" run --preset lm-network "$yeast" --voxel-size 56,56,200 -o "$work/yeast" --stage preprocess segment --quiet >/dev/null
  "$myomesh" convert "$work/yeast/labels.vdb" "$work/yeast.raw" --quiet
  cases="tubes yeast"
else
  echo "($yeast not found: the yeast mask is skipped)" >&2
fi

cat > "$work/skimage_skeleton.py" <<'PY'
# skeletonize_3d of a raw mask (label L, or every non-zero voxel with L = -1); prints JSON.
import json, sys, time
import numpy as np
from skimage.morphology import skeletonize_3d
raw, label = sys.argv[1], int(sys.argv[2])
meta = json.load(open(raw + ".json"))
nx, ny, nz = meta["dims"]
dtype = {"uint8": "u1", "int8": "i1", "uint16": "<u2", "int16": "<i2", "int32": "<i4", "float32": "<f4"}[meta["dtype"]]
a = np.fromfile(raw, dtype=dtype).reshape(nz, ny, nx)
mask = (a == label) if label >= 0 else (a != 0)
t = time.perf_counter()
s = skeletonize_3d(mask)
seconds = time.perf_counter() - t
print(json.dumps({"seconds": seconds, "input_voxels": int(mask.sum()), "skeleton_voxels": int((s != 0).sum())}))
PY

/usr/bin/python3 - "$work" "$myomesh" "$runs" $cases <<'PY'
import json, os, re, subprocess, sys, time
work, myomesh, runs, cases = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]

def timed(cmd):
    """(wall seconds, peak RSS MiB, stdout) of one run under /usr/bin/time -v."""
    t = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1)) / 1024
    return wall, rss, p.stdout

masks = {"tubes": (f"{work}/tubes.vdb", [], f"{work}/tubes.raw", -1, "256^3 random tubes"),
         "yeast": (f"{work}/yeast/labels.vdb", ["--label", "2"], f"{work}/yeast.raw", 2, "yeast stack, lm-network label 2")}
rows = []
for case in cases:
    vdb, extra, raw, label, name = masks[case]
    best_m = best_s = None
    for _ in range(runs):
        wall, rss, out = timed([myomesh, "skeleton", vdb, *extra, "-o", f"{work}/{case}-skeleton.vdb", "--json"])
        j = json.loads(out)
        if best_m is None or wall < best_m[0]:
            best_m = (wall, rss, j)
        wall, rss, out = timed(["/usr/bin/python3", f"{work}/skimage_skeleton.py", raw, str(label)])
        k = json.loads(out)
        if best_s is None or k["seconds"] < best_s[2]["seconds"]:
            best_s = (wall, rss, k)
    rows.append((name, best_m, best_s))

print(f"best of {runs}; load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} cores")
print("| mask | voxels | myomesh skeleton (whole command) | of it thinning | myomesh peak RSS | skimage skeletonize_3d | skimage peak RSS | skimage / myomesh |")
print("|---|---|---|---|---|---|---|---|")
for name, (mw, mr, j), (sw, sr, k) in rows:
    print(f"| {name} | {j['input_voxels']} -> {j['skeleton_voxels']} (skimage {k['skeleton_voxels']}) "
          f"| {mw:.3f} s ({j['seconds']:.3f} s in-process) | {j['thinning_seconds']:.3f} s | {mr:.0f} MiB "
          f"| {k['seconds']:.3f} s (python process {sw:.2f} s) | {sr:.0f} MiB | {k['seconds'] / mw:.2f}x (processes {sw / mw:.1f}x) |")
    if j["input_betti"] != j["skeleton_betti"]:
        print(f"  warning: {name}: Betti numbers changed {j['input_betti']} -> {j['skeleton_betti']}")
PY
