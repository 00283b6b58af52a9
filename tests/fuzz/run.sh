#!/usr/bin/env bash
# Runs every fuzz target of a fuzz build (`make fuzz`) for a bounded time on
# its corpus: the seeds fuzz_seeds writes, plus what earlier runs found (kept
# in the build directory). Prints the executions each reached; exits non-zero
# on a crash, a leak or a sanitizer report (the reproducer is in
# BUILD/fuzz-artifacts/).
# Usage: tests/fuzz/run.sh BUILD_DIR SECONDS_PER_TARGET [TARGET ...]
set -euo pipefail
build=${1:?usage: run.sh BUILD_DIR SECONDS [TARGET ...]}
seconds=${2:?usage: run.sh BUILD_DIR SECONDS [TARGET ...]}
shift 2
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(colmap_text colmap_binary manifest image_header tracker_service peer_service)
fi
corpus="$build/fuzz-corpus"
artifacts="$build/fuzz-artifacts"
logs="$build/fuzz-logs"
mkdir -p "$corpus" "$artifacts" "$logs"
"$build/tests/fuzz/fuzz_seeds" "$corpus"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=()
summary=""
for t in "${targets[@]}"; do
  echo "fuzz: $t for ${seconds} s"
  log="$logs/$t.log"
  # -max_len: inputs like the files these parsers meet, kilobytes (the
  # tracker's limits on a request are tested by its unit tests).
  if "$build/tests/fuzz/${t}_fuzz" -max_total_time="$seconds" -max_len=8192 \
      -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
      -artifact_prefix="$artifacts/$t-" "$corpus/$t" >"$log" 2>&1; then
    status=ok
  else
    status=FAILED
    failed+=("$t")
    tail -40 "$log"
  fi
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  summary+=$(printf '%-16s %-6s %10s execs %7s/s  cov %s' "$t" "$status" "$execs" "$rate" "$cov")$'\n'
done
echo "fuzz: ${seconds} s per target"
printf '%s' "$summary"
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: FAILED: ${failed[*]} (logs in $logs, reproducers in $artifacts)" >&2
  exit 1
fi
