#!/usr/bin/env bash
# Set-up on a fresh Debian 12 machine: install what is missing, build (Release), then
#   tools/setup.sh run   make the embedded default phantom and run em-dyad on it (prints the report's path)
#   tools/setup.sh test  run the whole test suite through CTest
# Idempotent; quiet when nothing is missing.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-run}
build=${MYOMESH_BUILD_DIR:-build}

packages=(g++ cmake make pkg-config libgtest-dev
  libopenvdb-dev libopenvdb-tools libboost-iostreams-dev libtbb-dev libopenmesh-dev libtet1.5-dev
  libcli11-dev nlohmann-json3-dev libtiff-dev libpng-dev python3-meshio python3-mrcfile python3-tifffile python3-openvdb)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "installing: ${missing[*]}" >&2
  sudo=""; [ "$(id -u)" -eq 0 ] || sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq >/dev/null
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

jobs=$(nproc)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -Wno-dev >/dev/null
if ! cmake --build "$build" -j "$jobs" >"$build/build.log" 2>&1; then
  grep -E -A5 'error' "$build/build.log" | head -80 >&2
  echo "build failed: see $build/build.log" >&2
  exit 1
fi

case "$mode" in
  run)
    out=out/em-dyad
    [ -f data/em-phantom/image.mrc ] || "$build/tools/myomesh" phantom em --out data/em-phantom --seed 1 --quiet
    "$build/tools/myomesh" info data/em-phantom/image.mrc
    # The paper's em-dyad recipe on the embedded default: every intermediate, the meshes,
    # manifest.json and report.md land in $out; the last line is the report's path.
    "$build/tools/myomesh" run --preset em-dyad data/em-phantom/image.mrc -o "$out" --quiet
    ;;
  test)
    ctest --test-dir "$build" --output-on-failure -j "$jobs"
    ;;
  *)
    echo "usage: tools/setup.sh [run|test]" >&2; exit 2 ;;
esac
