#!/usr/bin/env bash
# test.sh - install what is missing, build, and run every test circlemap has.
#
# Usage: scripts/test.sh [release] [asan] [fuzz]      (default: all three)
#
# Stages (each in its own build directory, so they never collide):
#   release  Release build in build/, ctest --output-on-failure.
#   asan     Debug build with -DCM_SANITIZE=ON (AddressSanitizer + UBSan,
#            leak checking on) in build-asan/, ctest again: the same tests
#            now also catch out-of-bounds accesses, leaks and undefined
#            behaviour.
#   fuzz     clang build with -DCM_FUZZ=ON in build-fuzz/; every
#            tests/fuzz/fuzz_*.c harness runs for FUZZ_SECONDS (default 60
#            when CI=true, 20 otherwise) on a copy of its seed corpus
#            tests/fuzz/corpus/<name without fuzz_>/ (a copy, so the stored
#            corpus only changes when someone commits new seeds). Any crash,
#            leak, sanitizer report or timeout fails the stage; the input
#            that did it is kept in build-fuzz/artifacts/.
#
# A later stage runs even when an earlier one failed, so one run reports
# everything; the exit status is non-zero if anything failed. Tests that
# need ../shared exit 77 without it, which ctest counts as skipped: the
# summary at the end shows passed / failed / skipped per stage and a total.
#
# Environment: JOBS (build and ctest parallelism, default: cores),
# FUZZ_SECONDS, CM_CTEST_TIMEOUT (seconds one test may take, default 900:
# two stages that each hit it still leave CI's 90 minutes room for the
# rest), CM_SKIP_DEPS=1 (do not check system packages),
# OPENBLAS_NUM_THREADS (default 1: ctest already runs one test per core, and
# BLAS threads on top of that would only oversubscribe the machine).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
JOBS="${JOBS:-$(nproc 2>/dev/null || echo 2)}"
export JOBS
CTEST_TIMEOUT="${CM_CTEST_TIMEOUT:-900}"
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
if [[ "${CI:-}" == "true" ]]; then
    FUZZ_SECONDS="${FUZZ_SECONDS:-60}"
else
    FUZZ_SECONDS="${FUZZ_SECONDS:-20}"
fi

stages=("$@")
[[ ${#stages[@]} -gt 0 ]] || stages=(release asan fuzz)
for s in "${stages[@]}"; do
    case "$s" in
        release|asan|fuzz) ;;
        *) echo "usage: scripts/test.sh [release] [asan] [fuzz]" >&2; exit 1 ;;
    esac
done

banner() { printf '\n==== %s ====\n' "$*"; }

# Summary rows, one per stage: name, passed, failed, skipped, note.
sum_name=(); sum_pass=(); sum_fail=(); sum_skip=(); sum_note=()
record() {
    sum_name+=("$1"); sum_pass+=("$2"); sum_fail+=("$3"); sum_skip+=("$4"); sum_note+=("$5")
}

# Count ctest's per-test result lines ("3/9 Test #3: name ....   Passed  0.1 sec").
# Anything that is neither Passed nor Skipped (Failed, Timeout, a signal,
# Not Run) is a failure.
count_ctest() {
    awk '/^ *[0-9]+\/[0-9]+ +Test +#[0-9]+:/ {
            if ($0 ~ /\*\*\*Skipped/) s++;
            else if ($0 ~ / Passed +[0-9.]+ sec/) p++;
            else f++;
         }
         END { printf "%d %d %d\n", p, f, s }' "$1"
}

# run_ctest_stage NAME DIR CMAKE_ARGS...: build everything, run ctest.
run_ctest_stage() {
    local name="$1" dir="$2"
    shift 2
    local t0=$SECONDS
    banner "$name: build ($dir)"
    if ! scripts/build.sh "$dir" "$@"; then
        record "$name" 0 1 0 "build failed"
        return 1
    fi
    banner "$name: ctest ($dir)"
    local log="$ROOT/$dir/ctest.log" rc=0
    (cd "$dir" && ctest --output-on-failure --no-tests=error -j "$JOBS" --timeout "$CTEST_TIMEOUT") 2>&1 \
        | tee "$log" || rc=$?
    local p f s
    read -r p f s < <(count_ctest "$log")
    if [[ $rc -ne 0 && $f -eq 0 ]]; then
        f=1 # ctest failed without a failing test line (no tests found, say)
    fi
    record "$name" "$p" "$f" "$s" "ctest, $((SECONDS - t0)) s"
    [[ $rc -eq 0 && $f -eq 0 ]]
}

stage_release() {
    run_ctest_stage release build -DCMAKE_BUILD_TYPE=Release
}

stage_asan() {
    ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" \
    UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}" \
        run_ctest_stage asan build-asan -DCMAKE_BUILD_TYPE=Debug -DCM_SANITIZE=ON
}

# The harnesses are linked with -fsanitize=fuzzer by CMake; the library gets
# -fsanitize=fuzzer-no-link here so that libFuzzer sees coverage inside the
# code under test, not only inside the ten-line harness, and CM_SANITIZE so
# that ASan instruments the library's own memory accesses.
stage_fuzz() {
    local t0=$SECONDS
    local -a names=()
    local src
    for src in tests/fuzz/fuzz_*.c; do
        [[ -e "$src" ]] || continue
        names+=("$(basename "$src" .c)")
    done
    banner "fuzz: ${#names[@]} harness(es), $FUZZ_SECONDS s each"
    if [[ ${#names[@]} -eq 0 ]]; then
        echo "fuzz: no tests/fuzz/fuzz_*.c harnesses yet"
        record fuzz 0 0 0 "no harnesses"
        return 0
    fi
    local -a targs=()
    local n
    for n in "${names[@]}"; do targs+=(-t "$n"); done
    if ! scripts/build.sh "${targs[@]}" build-fuzz \
            -DCMAKE_BUILD_TYPE=RelWithDebInfo \
            -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
            -DCM_FUZZ=ON -DCM_SANITIZE=ON \
            -DCMAKE_C_FLAGS=-fsanitize=fuzzer-no-link \
            -DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link; then
        record fuzz 0 1 0 "build failed"
        return 1
    fi
    local pass=0 fail=0 tmp
    tmp="$(mktemp -d "${TMPDIR:-/tmp}/circlemap-fuzz.XXXXXX")"
    mkdir -p build-fuzz/artifacts
    for n in "${names[@]}"; do
        local bin="build-fuzz/$n" corpus="tests/fuzz/corpus/${n#fuzz_}"
        local work="$tmp/$n" rc=0
        mkdir -p "$work/corpus" "$work/artifacts"
        if [[ -d "$corpus" ]]; then
            cp -R "$corpus/." "$work/corpus/"
        else
            echo "fuzz: warning: no seed corpus $corpus, starting from nothing"
        fi
        local -a extra=()
        [[ -f "tests/fuzz/$n.dict" ]] && extra+=("-dict=tests/fuzz/$n.dict")
        echo "fuzz: $n on $(find "$work/corpus" -type f | wc -l) seed(s) for $FUZZ_SECONDS s"
        ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}" \
        UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}" \
            "$bin" -max_total_time="$FUZZ_SECONDS" -timeout=30 -rss_limit_mb=4096 \
                -print_final_stats=1 -artifact_prefix="$work/artifacts/" "${extra[@]}" \
                "$work/corpus" >"$work/log" 2>&1 || rc=$?
        local found
        found=$(find "$work/artifacts" -type f | wc -l)
        if [[ $rc -eq 0 && $found -eq 0 ]]; then
            pass=$((pass + 1))
            echo "fuzz: $n ok: $(grep -E '^(#[0-9]+ +DONE|Done [0-9]+ runs)' "$work/log" | tail -n 1)"
        else
            fail=$((fail + 1))
            echo "fuzz: $n FAILED (exit $rc, $found artifact(s)); last lines of its log:"
            tail -n 60 "$work/log"
            cp "$work/log" "build-fuzz/artifacts/$n.log"
            cp -R "$work/artifacts/." build-fuzz/artifacts/ 2>/dev/null || true
            echo "fuzz: reproduce with: $bin build-fuzz/artifacts/<crash-file>"
        fi
    done
    rm -rf "$tmp"
    record fuzz "$pass" "$fail" 0 "fuzzers, $FUZZ_SECONDS s each, $((SECONDS - t0)) s"
    [[ $fail -eq 0 ]]
}

banner "dependencies"
scripts/install-deps.sh

overall=0
for s in "${stages[@]}"; do
    if ! "stage_$s"; then
        overall=1
    fi
done

banner "summary"
tp=0; tf=0; ts=0
for i in "${!sum_name[@]}"; do
    printf '%-8s %4d passed, %4d failed, %4d skipped   (%s)\n' \
        "${sum_name[$i]}" "${sum_pass[$i]}" "${sum_fail[$i]}" "${sum_skip[$i]}" "${sum_note[$i]}"
    tp=$((tp + sum_pass[i])); tf=$((tf + sum_fail[i])); ts=$((ts + sum_skip[i]))
done
if [[ $overall -ne 0 && $tf -eq 0 ]]; then
    tf=1 # a stage failed in a way that counted no test: never report all-green
fi
echo "total: $tp passed, $tf failed, $ts skipped"
exit $overall
