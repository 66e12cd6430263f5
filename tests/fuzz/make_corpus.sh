#!/bin/bash
# Seed corpus for the fuzz targets, made by the project: small phantoms (`myomesh phantom`)
# converted to every volume and mesh format, a sphere packing (PQR), seed files, the
# pipeline presets' configurations, a few hand-written files for the text variants the
# writers do not produce (ASCII PLY/STL, OBJ with quads and negative indices, JSON seeds),
# and the files of ../shared/data that are small.
#
#   tests/fuzz/make_corpus.sh BUILD_DIR OUT_DIR
#
# BUILD_DIR is a normal (release) build with tools/myomesh. OUT_DIR/<name>/ gets the seeds
# of target fuzz_<name> (mrc tiff raw vdb off obj ply stl vtk pqr seeds_csv seeds_json
# pipeline_config). Seeds larger than MAX_SEED_BYTES (default 65536) are left out.
# MYOMESH_SHARED_DATA overrides the shared data folder (default: ../shared/data beside the
# project). The fuzz_raw input is the sidecar JSON, a NUL byte, then the samples.
set -euo pipefail

if [ $# -ne 2 ]; then
    echo "usage: $0 BUILD_DIR OUT_DIR" >&2
    exit 2
fi
build=$1
out=$2
here=$(cd "$(dirname "$0")" && pwd)
myomesh=$build/tools/myomesh
shared=${MYOMESH_SHARED_DATA:-$here/../../../shared/data}
max=${MAX_SEED_BYTES:-65536}
[ -x "$myomesh" ] || { echo "$0: $myomesh not found (build the project first)" >&2; exit 1; }

work=$(mktemp -d "${TMPDIR:-/tmp}/myomesh-corpus.XXXXXX")
trap 'rm -rf "$work"' EXIT
targets="mrc tiff raw vdb off obj ply stl vtk pqr seeds_csv seeds_json pipeline_config"
for t in $targets; do mkdir -p "$out/$t"; done

m() { "$myomesh" "$@" -q >/dev/null 2>"$work/last.err" || { echo "$0: myomesh $* failed:" >&2; cat "$work/last.err" >&2; return 1; }; }
# try_m ARGS: like m, for conversions that may refuse (values that do not fit a sample type).
try_m() { "$myomesh" "$@" -q >/dev/null 2>&1; }
# seed TARGET FILE [NAME]: copies FILE into the target's folder unless it is too large.
seed() {
    local t=$1 f=$2 name=${3:-$(basename "$2")} size
    size=$(stat -c %s "$f")
    if [ "$size" -gt "$max" ]; then echo "skipped (${size} bytes): $f -> $t" >&2; return 0; fi
    cp "$f" "$out/$t/$name"
    chmod u+w "$out/$t/$name"
}
# raw_seed RAWFILE NAME: the sidecar, a NUL, the samples, as fuzz_raw reads them.
raw_seed() {
    { cat "$1.json"; printf '\0'; cat "$1"; } > "$work/$2.rawseed"
    seed raw "$work/$2.rawseed" "$2"
}

# Volumes: a small EM phantom (MRC), a small LM phantom (TIFF), their labels and
# distance fields (VDB), converted to the other formats and sample types.
m phantom em --scale 0.25 --seed 1 -o "$work/em"
m phantom lm --dims 24,24,8 --seed 1 -o "$work/lm"
seed mrc "$work/em/image.mrc" em_image.mrc
seed tiff "$work/lm/image.tif" lm_image.tif
for k in em lm; do
    seed vdb "$work/$k/labels.vdb" ${k}_labels.vdb
    seed vdb "$work/$k/sdf.vdb" ${k}_sdf.vdb
    for ext in mrc tif raw vdb; do
        src=$work/$k/image.mrc; [ $k = lm ] && src=$work/$k/image.tif
        for dtype in uint8 int16 float32; do
            [ $ext = vdb ] && [ $dtype != float32 ] && continue
            f=$work/${k}_image_$dtype.$ext
            if [ $ext = vdb ]; then m convert "$src" "$f"; else try_m convert "$src" "$f" --dtype $dtype || continue; fi
            case $ext in
                mrc) seed mrc "$f" ;;
                tif) seed tiff "$f" ;;
                raw) raw_seed "$f" "$(basename "$f")" ;;
                vdb) seed vdb "$f" ;;
            esac
        done
    done
    m convert "$work/$k/labels.vdb" "$work/${k}_labels.mrc"
    m convert "$work/$k/labels.vdb" "$work/${k}_labels.tif"
    m convert "$work/$k/labels.vdb" "$work/${k}_labels.raw"
    seed mrc "$work/${k}_labels.mrc"
    seed tiff "$work/${k}_labels.tif"
    raw_seed "$work/${k}_labels.raw" ${k}_labels.raw
done
try_m convert "$work/em/image.mrc" "$work/em_float16.mrc" --dtype float16 && seed mrc "$work/em_float16.mrc"
try_m convert "$work/lm/image.tif" "$work/lm_float16.tif" --dtype float16 && seed tiff "$work/lm_float16.tif"
try_m convert "$work/lm/image.tif" "$work/lm_float64.raw" --dtype float64 && raw_seed "$work/lm_float64.raw" lm_float64.raw

# Spheres, a density and its surface in every mesh format.
m pack "$work/em/labels.vdb" -o "$work/ttubule.pqr" --mode boundary --label 1 --depth 2 --radius 1
seed pqr "$work/ttubule.pqr"
m density "$work/ttubule.pqr" -o "$work/density.vdb"
seed vdb "$work/density.vdb"
m surface "$work/density.vdb" -o "$work/surface.ply"
for ext in off obj ply stl vtk; do
    [ $ext = ply ] || m convert "$work/surface.ply" "$work/surface.$ext"
    seed $ext "$work/surface.$ext"
done

# Seeds (CSV as `seeds` writes them).
m seeds "$work/em/image.mrc" -o "$work/em_seeds.csv"
seed seeds_csv "$work/em_seeds.csv"
m seeds "$work/lm/image.tif" -o "$work/lm_seeds.csv" --classes background,ttubule
seed seeds_csv "$work/lm_seeds.csv"

# The presets' configurations, as `run` records them in manifest.json. The input is a
# truncated image, so the first stage fails at once; the manifest is written all the same.
head -c 1100 "$work/em/image.mrc" > "$work/cut.mrc"
head -c 1100 "$work/em/image.mrc" > "$work/cut.tif"
for preset in em-dyad lm-network; do
    src=$work/cut.mrc name=image.mrc
    [ $preset = lm-network ] && src=$work/cut.tif name=image.tif
    "$myomesh" run "$src" --preset $preset -o "$work/run-$preset" -q >/dev/null 2>&1 || true
    if [ -f "$work/run-$preset/manifest.json" ]; then
        jq --arg name "$name" '.configuration | .input = $name' "$work/run-$preset/manifest.json" > "$work/$preset.json"
        seed pipeline_config "$work/$preset.json"
    else
        echo "$0: run --preset $preset left no manifest.json; no seed for it" >&2
    fi
done
# The configurations in docs/pipeline.md.
if [ -f "$here/../../docs/pipeline.md" ]; then
    awk -v dir="$work" '/^```json/ {n++; f=dir "/doc_config_" n ".json"; on=1; next} /^```/ {on=0} on {print > f}' \
        "$here/../../docs/pipeline.md"
    for f in "$work"/doc_config_*.json; do
        [ -f "$f" ] && jq -e '.stages' "$f" >/dev/null 2>&1 && seed pipeline_config "$f"
    done
fi

# Hand-written variants.
cat > "$out/ply/tetra_ascii.ply" <<'PLY'
ply
format ascii 1.0
comment a tetrahedron
element vertex 4
property float x
property float y
property float z
element face 4
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
0 0 1
3 0 2 1
3 0 1 3
3 0 3 2
3 1 2 3
PLY
cat > "$out/stl/tetra_ascii.stl" <<'STL'
solid tetra
facet normal 0 0 -1
 outer loop
  vertex 0 0 0
  vertex 0 1 0
  vertex 1 0 0
 endloop
endfacet
facet normal 0 -1 0
 outer loop
  vertex 0 0 0
  vertex 1 0 0
  vertex 0 0 1
 endloop
endfacet
endsolid tetra
STL
cat > "$out/obj/cube_quads.obj" <<'OBJ'
# a cube of quads; faces with v/vt/vn and negative indices
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 1
v 1 0 1
v 1 1 1
v 0 1 1
vt 0 0
vn 0 0 1
g cube
f 1 4 3 2
f 5/1 6/1 7/1 8/1
f 1//1 2//1 6//1 5//1
f -5/1/1 -6/1/1 -2/1/1 -1/1/1
f 1 5 8 4
f 2 3 7 6
OBJ
cat > "$out/off/tetra.off" <<'END_OFF'
OFF
# a tetrahedron and a quad-free face list
4 4 6
0 0 0
1 0 0
0 1 0
0 0 1
3 0 2 1
3 0 1 3
3 0 3 2
3 1 2 3
END_OFF
cat > "$out/vtk/tetra.vtk" <<'VTK'
# vtk DataFile Version 3.0
tetra
ASCII
DATASET POLYDATA
POINTS 4 float
0 0 0 1 0 0 0 1 0 0 0 1
POLYGONS 4 16
3 0 2 1
3 0 1 3
3 0 3 2
3 1 2 3
CELL_DATA 4
SCALARS marker int 1
LOOKUP_TABLE default
1 1 2 2
VTK
cat > "$out/pqr/two_atoms.pqr" <<'PQR'
REMARK   1 two spheres
REMARK   2 myomesh-isovalue shape=line radius_nm=1 spacing_nm=1 offset_nm=2 blobbyness=-0.5
ATOM      1  C   PSM     1      10.000  20.000  30.000  0.0000 10.0000
HETATM    2  O   PSM     2     -10.000   0.000   5.500  0.0000  5.0000
END
PQR
cat > "$out/seeds_csv/index_seeds.csv" <<'CSV'
# seeds by voxel index
i,j,k,class
1,2,3,ttubule
4,5,6,
0,0,0,background
CSV
cat > "$out/seeds_json/nm_seeds.json" <<'JSON'
{"seeds": [{"x_nm": 1.5, "y_nm": 2.5, "z_nm": 3.5, "class": "ttubule"},
           {"x_nm": -4, "y_nm": 0, "z_nm": 1e3, "class": ""}]}
JSON
cat > "$out/seeds_json/index_seeds.json" <<'JSON'
{"seeds": [{"index": [1, 2, 3], "class": "jsr"}, {"index": [0, 0, 0]}]}
JSON
cat > "$out/pipeline_config/skip_optional.json" <<'JSON'
{"input": "image.mrc", "input_voxel_size_nm": [5, 5, 10],
 "stages": [
  {"name": "segment", "command": "segment", "inputs": ["$input"], "output": "labels.vdb", "options": {"preset": "em-dyad"}},
  {"name": "skel", "command": "skeleton", "inputs": ["labels.vdb"], "output": "skeleton.vdb",
   "options": {"label": 2, "graph": "@graph.json", "extend-tips": true, "axis": [0, 0, 1]},
   "skip_unless_label": {"file": "labels.vdb", "label": 2, "name": "jsr"}},
  {"name": "pack", "command": "pack", "inputs": ["?skeleton.vdb", "labels.vdb"], "output": "jsr.pqr",
   "options": {"mode": "skeleton", "mask": "@labels.vdb", "voxel-size": 4.5}},
  {"name": "quality", "command": "quality", "inputs": ["jsr.pqr"], "options": {"histogram": "@q_"}}
 ]}
JSON

# Real files from ../shared/data that are small enough (the bad/ reproducers stay there:
# the test suite reads them from there).
if [ -d "$shared" ]; then
    while IFS= read -r f; do
        case "${f,,}" in
            *.mrc|*.map|*.rec|*.ccp4) t=mrc ;;
            *.tif|*.tiff) t=tiff ;;
            *.off|*.obj|*.ply|*.stl|*.vtk) t=${f##*.}; t=${t,,} ;;
            *) continue ;;
        esac
        seed $t "$f" "shared_$(basename "$f")"
    done < <(find "$shared" -path "$shared/bad" -prune -o -type f -size -$((max / 1024 + 1))k -print)
else
    echo "$0: no shared data at $shared" >&2
fi

for t in $targets; do
    echo "$t: $(ls "$out/$t" | wc -l) seeds, $(du -sk "$out/$t" | cut -f1) KiB"
done
