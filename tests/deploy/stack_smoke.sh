#!/usr/bin/env bash
# Smoke test of deploy/stack.yml on a single-node Docker Swarm: build the images, deploy
# the stack (Redis, two trackers, the origin, three peers, the viewer job), wait until the
# `scene` job has completed and every daemon's grpc.health.v1 says it serves, check that
# the viewer job's run completes with exit 0 and writes frames.csv and summary.json; then
# scale the trackers to one, SIGKILL one peer's container (`docker rm -f`) and run the
# viewer job again right away: it must complete too, through the other tracker, the
# origin and the other replicas. Exits 77 (skipped) where docker is not usable or this
# engine is a swarm worker.
#
#   tests/deploy/stack_smoke.sh
#
# It initialises a swarm if the engine is in none (and leaves it at the end); in one, it
# deploys beside what runs there. The stack's name is unique; on every exit it is removed,
# its network awaited, its volumes removed.
# Environment: IBR_SMOKE_KEEP=1 keeps the viewer's outputs; IBR_SMOKE_SKIP_BUILD=1 takes
# the ibr-node:latest, ibr-viewer:latest and ibr-redis:latest there are (quick reruns);
# IBR_SMOKE_BUDGET_S (default 2150) bounds the whole run before the cleanup, which takes
# at most 3 minutes more (ctest gives it 2400 s).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
stack_file="$root/deploy/stack.yml"

if ! timeout 20 docker info >/dev/null 2>&1; then
  echo "stack_smoke: docker is not usable here: skipped"
  exit 77
fi
swarm_state=$(timeout 20 docker info -f '{{.Swarm.LocalNodeState}}')
case "$swarm_state" in
  inactive) ;;
  active)
    if [ "$(timeout 20 docker info -f '{{.Swarm.ControlAvailable}}')" != true ]; then
      echo "stack_smoke: this engine is a swarm worker (stacks deploy from a manager): skipped"
      exit 77
    fi
    # Tasks on another node would find neither the images nor the volumes built here.
    nodes=$(timeout 20 docker info -f '{{.Swarm.Nodes}}')
    if [ "$nodes" != 1 ]; then
      echo "stack_smoke: this engine manages a swarm of $nodes nodes, not one: skipped"
      exit 77
    fi
    ;;
  *)
    echo "stack_smoke: the engine's swarm state is '$swarm_state', neither inactive nor active" >&2
    exit 1
    ;;
esac

smoke_name=stack_smoke
smoke_budget_s=${IBR_SMOKE_BUDGET_S:-2150}
# shellcheck source=tests/deploy/smoke_lib.sh
source "$root/tests/deploy/smoke_lib.sh"

stack="ibrsmoke$$"
work=$(mktemp -d -p "${TMPDIR:-/tmp}" ibr-stack-smoke.XXXXXX)
initialised_swarm=0
gwbridge_before=0
docker network inspect docker_gwbridge >/dev/null 2>&1 && gwbridge_before=1
daemons=(redis tracker origin peer)
torn_down=0

# teardown: removes the stack, waits for its tasks and network to go, removes its
# volumes; fails if the stack or a volume could not be removed.
teardown() {
  local ok=0
  if timeout 60 docker stack ls --format '{{.Name}}' 2>/dev/null | grep -qx "$stack"; then
    timeout 60 docker stack rm "$stack" >/dev/null 2>&1 || {
      echo "stack_smoke: warning: docker stack rm $stack failed" >&2
      ok=1
    }
  fi
  # `stack rm` returns before the tasks are gone: wait for their containers (named
  # SERVICE.SLOT.TASK) and the network (a volume in use cannot be removed; a network left
  # behind holds its subnet). The containers of completed job tasks outlive the stack
  # (Docker 20.10): remove those that have exited, and after 30 s whatever is left.
  local i left exited
  for i in $(seq 90); do
    exited=$(docker ps -aq --filter "name=^${stack}_" --filter status=exited)
    # shellcheck disable=SC2086
    [ -z "$exited" ] || docker rm $exited >/dev/null 2>&1 || true
    left=$(docker ps -aq --filter "name=^${stack}_")
    if [ -n "$left" ] && [ "$i" -ge 30 ]; then
      # shellcheck disable=SC2086
      docker rm -f $left >/dev/null 2>&1 || true
    fi
    if [ -z "$left" ] && ! docker network inspect "${stack}_default" >/dev/null 2>&1 &&
      ! docker network inspect "${stack}_store" >/dev/null 2>&1; then
      break
    fi
    sleep 1
  done
  local volumes
  volumes=$(docker volume ls -q --filter "label=com.docker.stack.namespace=$stack")
  if [ -n "$volumes" ]; then
    # shellcheck disable=SC2086
    timeout 60 docker volume rm $volumes >/dev/null || {
      echo "stack_smoke: warning: could not remove the volumes" $volumes >&2
      ok=1
    }
  fi
  torn_down=1
  return "$ok"
}

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 77 ]; then
    echo "stack_smoke: FAILED (exit $rc); tasks and logs:" >&2
    for s in scene "${daemons[@]}" viewer; do
      timeout 30 docker service ps --no-trunc "${stack}_$s" >&2 2>/dev/null || true
      timeout 30 docker service logs --no-task-ids --tail 30 "${stack}_$s" >&2 2>/dev/null || true
    done
  fi
  [ "$torn_down" = 1 ] || teardown || true
  if [ "$initialised_swarm" = 1 ]; then
    timeout 60 docker swarm leave --force >/dev/null ||
      echo "stack_smoke: warning: docker swarm leave failed" >&2
    if [ "$gwbridge_before" = 0 ]; then
      timeout 30 docker network rm docker_gwbridge >/dev/null 2>&1 || true
    fi
  fi
  if [ "${IBR_SMOKE_KEEP:-0}" = 1 ]; then
    echo "stack_smoke: outputs kept in $work"
  else
    rm -rf "$work"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

phase "base image"
timeout "$(bound 600)" "$root/deploy/build-base-image.sh"
phase_end

# The same images, tags and build cache as tests/deploy/compose_smoke.sh (which builds
# them with compose), so that CI compiles ibr once for both.
phase "build images"
if [ "${IBR_SMOKE_SKIP_BUILD:-0}" = 1 ] &&
    docker image inspect ibr-node:latest ibr-viewer:latest ibr-redis:latest >/dev/null 2>&1; then
  echo "stack_smoke: IBR_SMOKE_SKIP_BUILD=1: the existing ibr-node, ibr-viewer and ibr-redis images"
else
  for target in node viewer; do
    timeout "$(bound 1800)" docker build -q -f "$root/deploy/Dockerfile" --target "$target" \
      -t "ibr-$target:latest" "$root"
  done
  timeout "$(bound 600)" docker build -q -t ibr-redis:latest - <"$root/deploy/redis.Dockerfile"
fi
phase_end

phase "swarm"
if [ "$swarm_state" = inactive ]; then
  # The address of the default route: an engine with several addresses needs one named.
  addr=$(ip -o route get 1.1.1.1 2>/dev/null | sed -n 's/.* src \([^ ]*\).*/\1/p') || addr=
  initialised_swarm=1
  timeout "$(bound 60)" docker swarm init ${addr:+--advertise-addr "$addr"} >/dev/null
  echo "stack_smoke: initialised a single-node swarm${addr:+ advertising $addr}"
else
  echo "stack_smoke: deploying into the swarm this engine manages"
fi
phase_end

phase "deploy"
timeout "$(bound 120)" docker stack deploy --resolve-image never -c "$stack_file" "$stack"
phase_end

# task_state TASK: "STATE EXIT" of a swarm task (EXIT empty until its container exits).
task_state() {
  docker inspect -f '{{.Status.State}} {{if .Status.ContainerStatus}}{{.Status.ContainerStatus.ExitCode}}{{end}}' "$1"
}

# wait_job SERVICE KNOWN_TASKS CAP: waits for a task of the job SERVICE that is not in
# KNOWN_TASKS (space-separated ids) to end, and fails unless it completed with exit 0.
wait_job() {
  local service=$1 known=" $2 " cap
  cap=$(bound "$3")
  local deadline=$(( $(date +%s) + cap )) task state
  while :; do
    for task in $(docker service ps -q "$service"); do
      [[ "$known" == *" $task "* ]] && continue
      state=$(task_state "$task")
      case "$state" in
        "complete 0") echo "stack_smoke: $service task $task completed (exit 0)"; return 0 ;;
        complete* | failed* | rejected* | shutdown* | orphaned*)
          echo "stack_smoke: $service task $task ended: $state" >&2
          exit 1
          ;;
      esac
    done
    if [ "$(date +%s)" -ge "$deadline" ]; then
      echo "stack_smoke: no task of $service completed within $cap s" >&2
      exit 1
    fi
    sleep 1
  done
}

phase "scene job"
wait_job "${stack}_scene" "" 600
phase_end

# Every running task of each daemon service healthy, as many as its replicas.
phase "wait healthy"
cap=$(bound 300)
deadline=$(( $(date +%s) + cap ))
while :; do
  pending=()
  for s in "${daemons[@]}"; do
    service="${stack}_$s"
    want=$(docker service inspect -f '{{.Spec.Mode.Replicated.Replicas}}' "$service")
    healthy=0
    for task in $(docker service ps -q --filter desired-state=running "$service"); do
      container=$(docker inspect -f '{{if .Status.ContainerStatus}}{{.Status.ContainerStatus.ContainerID}}{{end}}' "$task")
      [ -n "$container" ] || continue
      health=$(docker inspect -f '{{if .State.Health}}{{.State.Health.Status}}{{end}}' "$container" 2>/dev/null || true)
      [ "$health" = healthy ] && healthy=$(( healthy + 1 ))
    done
    [ "$healthy" -ge "$want" ] || pending+=("$s:$healthy/$want")
  done
  [ ${#pending[@]} -eq 0 ] && break
  if [ "$(date +%s)" -ge "$deadline" ]; then
    echo "stack_smoke: not healthy after $cap s: ${pending[*]}" >&2
    exit 1
  fi
  sleep 2
done
phase_end

# The trackers answer by their service name on the attachable overlay network, over
# TLS, as the viewer (its identity is in the stack's `tls` volume).
timeout "$(bound 60)" docker run --rm --network "${stack}_default" -v "${stack}_tls:/tls:ro" \
  ibr-node:latest --tls /tls/viewer health tracker:7700
# Redis is not on that network: from it, its name does not even resolve (a reply, PONG
# or NOAUTH, would mean the viewer could reach the directory's store).
reply=$(timeout "$(bound 60)" docker run --rm --network "${stack}_default" \
  --entrypoint redis-cli ibr-redis:latest -h redis -p 6379 ping 2>&1 || true)
if printf '%s' "$reply" | grep -qE 'PONG|NOAUTH'; then
  echo "stack_smoke: Redis answers on the network the viewer is on: $reply" >&2
  exit 1
fi

# check_view RUN: copies the viewer's /out/view into $work/RUN, which must hold
# frames.csv (one row per frame) and summary.json, then empties /out for the next run.
check_view() {
  local out="$work/$1"
  mkdir -p "$out"
  timeout "$(bound 60)" docker run --rm --user 0 --entrypoint /bin/sh -v "${stack}_out:/out" \
    ibr-node:latest -ec 'tar -C /out/view -c . && rm -rf /out/view' | tar -C "$out" -x
  local file frames rows
  for file in frames.csv summary.json; do
    [ -s "$out/$file" ] || { echo "stack_smoke: the viewer wrote no $file" >&2; exit 1; }
  done
  frames=$(sed -n 's/^ *"frames": \([0-9]*\),$/\1/p' "$out/summary.json")
  rows=$(( $(wc -l <"$out/frames.csv") - 1 ))
  if [ -z "$frames" ] || [ "$frames" -lt 1 ] || [ "$rows" -ne "$frames" ]; then
    echo "stack_smoke: summary.json says ${frames:-no} frames, frames.csv has $rows rows" >&2
    exit 1
  fi
  echo "stack_smoke: viewer ($1): $frames frames;" \
    "$(sed -n 's/^ *"\(ideal_share\|bytes_per_source\)": \(.*\),$/\1 \2/p' "$out/summary.json" | tr '\n' ' ')"
}

# The job's first iteration started with the stack; it waited for the scene with the
# origin and the three peers live at the tracker.
phase "viewer, full swarm"
wait_job "${stack}_viewer" "" 600
check_view run1
phase_end

phase "scale trackers to 1"
timeout "$(bound 60)" docker service scale -d "${stack}_tracker=1" >/dev/null
deadline=$(( $(date +%s) + $(bound 60) ))
until [ "$(docker ps -q --filter "label=com.docker.swarm.service.name=${stack}_tracker" | wc -l)" -eq 1 ]; do
  if [ "$(date +%s)" -ge "$deadline" ]; then
    echo "stack_smoke: still more than one tracker container after 60 s" >&2
    exit 1
  fi
  sleep 1
done
phase_end

# SIGKILL, no Leave: the tracker lists peer2 until its lease runs out, and the swarm
# starts a new task in slot 2 a few seconds later.
phase "kill peer2"
victim=$(docker ps --filter "label=com.docker.swarm.service.name=${stack}_peer" --format '{{.ID}} {{.Label "com.docker.swarm.task.name"}}' |
  awk -v name="${stack}_peer.2." 'index($2, name) == 1 { print $1; exit }')
[ -n "$victim" ] || { echo "stack_smoke: no running container of ${stack}_peer.2" >&2; exit 1; }
timeout "$(bound 60)" docker rm -f "$victim" >/dev/null
phase_end

# At once: the viewer waits for the origin and two peers only.
phase "viewer, after the faults"
known=$(docker service ps -q "${stack}_viewer" | tr '\n' ' ')
timeout "$(bound 60)" docker service update -d --force --env-add IBR_VIEWER_PEERS=3 \
  "${stack}_viewer" >/dev/null
wait_job "${stack}_viewer" "$known" 600
check_view run2
phase_end

# Every daemon kept its lease through the one tracker left: once the viewer's lease is
# past its TTL (10 s), the corridor has exactly the origin and the three peers live
# (peer2 as its new task).
phase "leases after the faults"
sleep 11
cap=$(bound 30)
deadline=$(( $(date +%s) + cap ))
until live=$(docker run --rm --network "${stack}_default" -v "${stack}_tls:/tls:ro" \
      ibr-viewer:latest --tls /tls/viewer scenes --tracker tracker:7700 |
      awk '$2 == "corridor" { print $4 }') && [ "$live" = 4 ]; do
  if [ "$(date +%s)" -ge "$deadline" ]; then
    echo "stack_smoke: the tracker lists ${live:-no} live peers of the corridor, not 4" >&2
    exit 1
  fi
  sleep 2
done
echo "stack_smoke: the corridor has 4 live peers at the remaining tracker"
phase_end

phase "teardown"
teardown
phase_end

print_timings
echo "stack_smoke: PASS"
