#!/usr/bin/env bash
# Meshing-stage benchmark in one run: rasterizeDensity against a dense reference, extractSurface
# against VTK's vtkFlyingEdges3D (python3-vtk9, /usr/bin/python3) on the same grids, improveMesh
# on single-TT.off and a ~100k-vertex isosurface. Inputs: label 1 of the EM phantom and a
# synthetic tube shell of 1.1e6 spheres. Prints markdown tables; ratios are from this run.
# Usage: tools/bench/run_mesh.sh [single-TT.off]
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${MYOMESH_BUILD_DIR:-build}
mesh=${1:-../shared/data/mesh/single-TT.off}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/tools/myomesh" phantom em --out "$work/phantom" -q
args=(--labels "$work/phantom/labels.vdb" --work "$work")
[ -f "$mesh" ] && args+=(--mesh "$mesh")
"$build/tools/bench_mesh" "${args[@]}" > "$work/myomesh.json"
/usr/bin/python3 - "$work/myomesh.json" > "$work/vtk.json" <<'PY'
# vtkFlyingEdges3D on the dense raw grids bench_mesh wrote; times only Update().
import json, sys, time
import numpy as np
import vtk
from vtk.util import numpy_support
m = json.load(open(sys.argv[1]))
vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(1)
out = {}
for name, row in m["surface"].items():
    d = row["dense"]
    values = np.fromfile(d["path"], dtype=np.float32)
    image = vtk.vtkImageData()
    image.SetDimensions(*d["dims"])
    image.SetSpacing(d["spacing"], d["spacing"], d["spacing"])
    image.SetOrigin(*d["origin"])
    image.GetPointData().SetScalars(numpy_support.numpy_to_vtk(values, deep=False))
    fe = vtk.vtkFlyingEdges3D()
    fe.SetInputData(image)
    fe.SetValue(0, row["isovalue"])
    fe.ComputeNormalsOff(); fe.ComputeGradientsOff(); fe.ComputeScalarsOff()
    t0 = time.perf_counter(); fe.Update(); s = time.perf_counter() - t0
    out[name] = {"seconds": s, "triangles": fe.GetOutput().GetNumberOfCells(), "dense_voxels": int(values.size)}
print(json.dumps(out))
PY
/usr/bin/python3 - "$work/myomesh.json" "$work/vtk.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1])); v = json.load(open(sys.argv[2]))
ra = m["rasterize"]
print("### rasterization (rasterizeDensity vs a dense single-thread reference)\n")
print("| input | spheres | voxel updates | sparse 1t s | sparse 2t s | dense 1t s | spheres/s 1t | spheres/s 2t | updates/s 1t | updates/s 2t | dense/sparse 1t | max rel. diff | grid MB | dense MB |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for name in ("phantom", "shell"):
    r = ra[name]
    print(f"| {name} | {r['spheres']} | {r['voxel_updates']:.3g} | {r['seconds_1t']:.3f} | {r['seconds_2t']:.3f} | {r['dense_seconds']:.3f} | "
          f"{r['spheres'] / r['seconds_1t']:.3g} | {r['spheres'] / r['seconds_2t']:.3g} | {r['voxel_updates'] / r['seconds_1t']:.3g} | "
          f"{r['voxel_updates'] / r['seconds_2t']:.3g} | {r['dense_seconds'] / r['seconds_1t']:.2f} | {r['max_relative_difference']:.1e} | "
          f"{r['grid_bytes'] / 1e6:.1f} | {r['dense_bytes'] / 1e6:.1f} |")
print("\n### surface (1 thread; VTK contours the same grid as a dense array)\n")
print("| input | dense voxels | extractSurface s | triangles | volumeToMesh s | VTK FlyingEdges3D s | VTK triangles | VTK / extractSurface | VTK / volumeToMesh |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
for name in ("phantom", "shell"):
    r = m["surface"][name]; p = v[name]
    print(f"| {name} | {p['dense_voxels']:.3g} | {r['extract_surface_seconds']:.3f} | {r['triangles']} | {r['volume_to_mesh_seconds']:.3f} | "
          f"{p['seconds']:.3f} | {p['triangles']} | {p['seconds'] / r['extract_surface_seconds']:.2f} | {p['seconds'] / r['volume_to_mesh_seconds']:.2f} |")
print("\n### improve (improveMesh, default targets 20-140 degrees)\n")
print("| mesh | vertices | iterations | angles before | angles after | 1t s | 2t s | vertices/s 1t | vertices/s 2t | speed-up |")
print("|---|---:|---:|---|---|---:|---:|---:|---:|---:|")
for name, r in m["improve"].items():
    print(f"| {name} | {r['vertices']} | {r['iterations']} | {r['min_angle_before']:.1f}-{r['max_angle_before']:.1f} | "
          f"{r['min_angle_after']:.1f}-{r['max_angle_after']:.1f} | {r['seconds_1t']:.3f} | {r['seconds_2t']:.3f} | "
          f"{r['vertices_per_s_1t']:.3g} | {r['vertices_per_s_2t']:.3g} | {r['seconds_1t'] / r['seconds_2t']:.2f}x |")
ph, sh = m["phantom"], m["shell"]
print(f"\ninputs: EM phantom label 1 ({ph['mask_voxels']} voxels of {ph['voxel_nm']} nm, {ph['spheres']} spheres, density voxel {ph['voxel_nm'] / 2} nm); "
      f"tube shell R {sh['radius_nm']} nm x {sh['length_nm']} nm ({sh['spheres']} spheres of 1 nm, density voxel 1 nm)")
PY
