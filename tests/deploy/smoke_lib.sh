# Shared by the deploy smoke tests (sourced, not run): a time budget for the whole
# run, and named phases whose durations are printed at the end.
#
#   smoke_name=stack_smoke; smoke_budget_s=2150; source tests/deploy/smoke_lib.sh
#   phase "build"; ...; phase_end
#   timeout "$(bound 300)" CMD...     # 300 s, or what is left of the budget
#   print_timings

budget_end=$(( $(date +%s) + smoke_budget_s ))
# bound CAP: seconds for the next step, CAP or what is left of the budget.
bound() {
  local rest=$(( budget_end - $(date +%s) ))
  if [ "$rest" -lt 1 ]; then
    echo "$smoke_name: out of time (IBR_SMOKE_BUDGET_S)" >&2
    exit 124
  fi
  echo $(( $1 < rest ? $1 : rest ))
}

timings=()
phase_start=0
total_start=$(date +%s.%N)
phase() { phase_name=$1; phase_start=$(date +%s.%N); echo "== $phase_name"; }
phase_end() {
  local took
  took=$(awk -v a="$phase_start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  timings+=("$(printf '%-28s %7s s' "$phase_name" "$took")")
  echo "== $phase_name: ${took} s"
}
print_timings() {
  local total
  total=$(awk -v a="$total_start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  echo "$smoke_name: timings"
  printf '  %s\n' "${timings[@]}"
  printf '  %-28s %7s s\n' total "$total"
}
