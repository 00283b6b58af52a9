# Shared by the deploy smoke tests (sourced, not run): the skip where Docker does
# not answer, a time budget for the whole run, named phases whose durations are
# printed at the end, and what every cleanup ends with.
#
#   smoke_name=stack_smoke; source tests/deploy/smoke_lib.sh
#   skip_unless_docker
#   cleanup() { local rc=$?; trap - EXIT INT TERM; ...; finish_cleanup "$rc"; }
#   on_exit cleanup
#   start_budget 2150
#   phase "build"; ...; phase_end
#   timeout "$(bound 300)" CMD...     # 300 s, or what is left of the budget
#   print_timings

# skip_unless_docker: exits 77 (skipped) where the Docker engine does not answer.
skip_unless_docker() {
  if ! timeout 20 docker info >/dev/null 2>&1; then
    echo "$smoke_name: docker is not usable here: skipped"
    exit 77
  fi
}

# finish_cleanup RC: keeps $work where IBR_SMOKE_KEEP=1, else removes it; exits RC.
finish_cleanup() {
  if [ "${IBR_SMOKE_KEEP:-0}" = 1 ]; then
    echo "$smoke_name: outputs kept in $work"
  else
    rm -rf "$work"
  fi
  exit "$1"
}

# on_exit FUNCTION: runs FUNCTION on every exit; INT and TERM exit (130, 143) to it.
on_exit() {
  trap "$1" EXIT
  trap 'exit 130' INT
  trap 'exit 143' TERM
}

# start_budget SECONDS: the run from now on has SECONDS in all (bound) and is
# timed from here (print_timings).
start_budget() {
  budget_end=$(( $(date +%s) + $1 ))
  total_start=$(date +%s.%N)
}

# bound CAP: seconds for the next step, CAP or what is left of the budget.
bound() {
  local rest=$(( budget_end - $(date +%s) ))
  if [ "$rest" -lt 1 ]; then
    echo "$smoke_name: out of time (IBR_SMOKE_BUDGET_S)" >&2
    exit 124
  fi
  echo $(( $1 < rest ? $1 : rest ))
}

# wait_healthy SECONDS INTERVAL CHECK: runs CHECK every INTERVAL s until it leaves
# the array `pending` (what is not healthy yet) empty; after SECONDS, fails naming it.
wait_healthy() {
  local deadline=$(( $(date +%s) + $1 ))
  while :; do
    pending=()
    "$3"
    [ ${#pending[@]} -eq 0 ] && return 0
    if [ "$(date +%s)" -ge "$deadline" ]; then
      echo "$smoke_name: not healthy after $1 s: ${pending[*]}" >&2
      exit 1
    fi
    sleep "$2"
  done
}

timings=()
phase_start=0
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
