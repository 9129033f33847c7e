#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang) and runs each for SECONDS (default 30), as many
# at once as there are cores; fails when any target finds a crash, leak, timeout or UB.
# New inputs go to a scratch corpus, not to fuzz/corpus; what a failing target found is in
# $SHUFA_FUZZ_OUT/<target>/ (crash-*, leak-*, timeout-*) and its log beside it.
#   tools/fuzz.sh [SECONDS]    env: SHUFA_FUZZ_BUILD_DIR (build-fuzz), SHUFA_FUZZ_OUT
#                              (build-fuzz/fuzz-runs), SHUFA_FUZZ_TARGETS (all five)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-30}"
build="${SHUFA_FUZZ_BUILD_DIR:-build-fuzz}"
out="${SHUFA_FUZZ_OUT:-$build/fuzz-runs}"
targets=(${SHUFA_FUZZ_TARGETS:-fuzz_decompose fuzz_gesture fuzz_responses fuzz_api_json fuzz_codec})
jobs="$(nproc)"

# -O1 with line tables only: sanitizer reports keep file:line, and the build (most of this
# stage's time in CI) is much cheaper than -O2 -g. Same flags in sanitize.sh and fuzz.sh:
# they share the build.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Sanitize "-DCMAKE_CXX_FLAGS_SANITIZE=-O1 -gline-tables-only" \
  -DCMAKE_CXX_COMPILER=clang++ -DSHUFA_FUZZ=ON -DSHUFA_WERROR=ON >/dev/null
cmake --build "$build" -j"$jobs" --target shufa_fuzzers

# Leaks inside system libraries only (docs/reliability.md); never our code.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:symbolize=1"
export LSAN_OPTIONS="suppressions=$PWD/tools/sanitizer/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"

run() {
  local target="$1" dir="$out/$1"
  rm -rf "$dir" && mkdir -p "$dir/corpus"
  if "$build/fuzz/$target" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2560 \
      -print_final_stats=1 -artifact_prefix="$dir/" "$dir/corpus" "fuzz/corpus/$target" \
      >"$dir/log.txt" 2>&1; then
    echo "$target: ok, $(grep -o 'stat::number_of_executed_units: *[0-9]*' "$dir/log.txt" |
      grep -o '[0-9]*$') runs in ${seconds} s, corpus $(ls "$dir/corpus" | wc -l) new inputs"
  else
    echo "$target: FAILED (log: $dir/log.txt)"
    grep -E '^(==[0-9]+==ERROR|SUMMARY|.*runtime error)' "$dir/log.txt" | head -5 || true
    return 1
  fi
}

failed=0
pids=()
for target in "${targets[@]}"; do
  run "$target" & pids+=($!)
  if ((${#pids[@]} >= jobs)); then
    wait "${pids[0]}" || failed=1
    pids=("${pids[@]:1}")
  fi
done
for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
exit "$failed"
