#!/bin/bash
# Runs the fuzz targets one after the other, each for SECONDS, and prints per target its
# executions per second and coverage from libFuzzer's final statistics.
#
#   tests/fuzz/run_fuzzers.sh BUILD_DIR SECONDS [TARGET...]
#
# BUILD_DIR is a -DMYOMESH_FUZZ=ON build (tests/fuzz/fuzz_*). TARGETs are the names without
# "fuzz_" (default: all): mrc tiff raw vdb off obj ply stl vtk pqr seeds_csv seeds_json
# pipeline_config. Each target's corpus is SEEDS/<t> (from make_corpus.sh; read only),
# tests/fuzz/regression/<t> (read only) and OUT/corpus/<t> (where new inputs go).
# Environment:
#   SEEDS  seed corpus folder (default BUILD_DIR/fuzz-seeds; made with make_corpus.sh if
#          missing and MYOMESH_RELEASE_BUILD, default ../build, has tools/myomesh)
#   OUT    output folder (default BUILD_DIR/fuzz-out): corpus/<t>/, crashes/<t>/ (crash-*,
#          leak-*, timeout-*, oom-*, slow-unit-*), logs/<t>.log, summary.txt
#   FORK   N > 0: libFuzzer's -fork=N with crashes, OOMs and timeouts ignored, so a run
#          collects every crash it finds instead of stopping at the first (default 0)
#   FUZZ_ARGS  more libFuzzer flags
# The exit status is 1 when any target left a crash, leak, timeout or OOM.
set -euo pipefail

if [ $# -lt 2 ]; then
    echo "usage: $0 BUILD_DIR SECONDS [TARGET...]" >&2
    exit 2
fi
build=$(cd "$1" && pwd)
seconds=$2
shift 2
here=$(cd "$(dirname "$0")" && pwd)
all="mrc tiff raw vdb off obj ply stl vtk pqr seeds_csv seeds_json pipeline_config"
targets=${*:-$all}
seeds=${SEEDS:-$build/fuzz-seeds}
out=${OUT:-$build/fuzz-out}
fork=${FORK:-0}
release=${MYOMESH_RELEASE_BUILD:-$here/../../build}

if [ ! -d "$seeds" ]; then
    if [ -x "$release/tools/myomesh" ]; then
        "$here/make_corpus.sh" "$release" "$seeds"
    else
        echo "$0: no seed corpus at $seeds and no $release/tools/myomesh to make one; starting empty" >&2
    fi
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$here/lsan.supp:print_suppressions=0}
mkdir -p "$out/logs"
summary=$out/summary.txt
printf '%-16s %-8s %10s %9s %7s %7s %6s %8s  %s\n' target status execs exec/s cov ft corp rss_mb artifacts | tee "$summary"
failed=0
for t in $targets; do
    bin=$build/tests/fuzz/fuzz_$t
    if [ ! -x "$bin" ]; then echo "$0: $bin not built" >&2; failed=1; continue; fi
    mkdir -p "$out/corpus/$t" "$out/crashes/$t"
    dirs=("$out/corpus/$t")
    [ -d "$seeds/$t" ] && dirs+=("$seeds/$t")
    [ -d "$here/regression/$t" ] && dirs+=("$here/regression/$t")
    log=$out/logs/$t.log
    args=(-max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 -print_final_stats=1
          -artifact_prefix="$out/crashes/$t/")
    [ "$fork" -gt 0 ] && args+=(-fork="$fork" -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1)
    # shellcheck disable=SC2086
    nice -n 10 timeout --kill-after=30 $((seconds + 120)) "$bin" "${args[@]}" ${FUZZ_ARGS:-} "${dirs[@]}" >"$log" 2>&1 || true
    # The final statistics; in fork mode the last progress line stands in for them.
    execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
    rate=$(grep -o 'stat::average_exec_per_sec: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
    rss=$(grep -o 'stat::peak_rss_mb: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
    last=$(grep -E '^#[0-9]+.*cov: [0-9]+' "$log" | tail -1 || true)
    cov=$(sed -nE 's/.*cov: ([0-9]+).*/\1/p' <<<"$last")
    ft=$(sed -nE 's/.*ft: ([0-9]+).*/\1/p' <<<"$last")
    corp=$(sed -nE 's/.*corp: ([0-9]+).*/\1/p' <<<"$last")
    [ -n "$execs" ] || execs=$(sed -nE 's/^#([0-9]+).*/\1/p' <<<"$last")
    [ -n "$rate" ] || rate=$(sed -nE 's/.*exec\/s: ([0-9]+).*/\1/p' <<<"$last")
    [ -n "$rss" ] || rss=$(sed -nE 's/.*rss: ([0-9]+)Mb.*/\1/p' <<<"$last")
    artifacts=$(find "$out/crashes/$t" -type f | wc -l)
    status=ok
    if [ "$artifacts" -gt 0 ]; then
        status=$(find "$out/crashes/$t" -type f -printf '%f\n' | sed -E 's/-[0-9a-f]{40}$//' | sort -u | paste -sd, -)
        failed=1
    elif ! grep -q 'Done [0-9]* runs\|INFO: fuzzed for\|stat::number_of_executed_units' "$log"; then
        status=broken; failed=1
    fi
    printf '%-16s %-8s %10s %9s %7s %7s %6s %8s  %s\n' "$t" "$status" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" \
        "${corp:-?}" "${rss:-?}" "$artifacts" | tee -a "$summary"
done
echo "logs: $out/logs/  artifacts: $out/crashes/  summary: $summary"
exit $failed
