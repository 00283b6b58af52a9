#!/usr/bin/env bash
# Smoke test of deploy/docker-compose.yml: build the images, bring up the tracker, the
# origin and three peers, wait until grpc.health.v1 says they serve, run the viewer, then
# SIGKILL one peer and run the viewer again: it must still finish, from the origin and the
# other replicas. Exits 77 (skipped) where docker is not usable.
#
#   tests/deploy/compose_smoke.sh
#
# Environment: IBR_SMOKE_VIEWER=view|fetch picks the viewer command (default `view`, the
# compose file's; `fetch` runs `ibr fetch --all` instead); IBR_SMOKE_KEEP=1 keeps the
# output directory; IBR_SMOKE_SKIP_BUILD=1 takes the ibr-node:latest and ibr-viewer:latest
# there are (quick reruns);
# IBR_SMOKE_BUDGET_S (default 2150) bounds the whole run before the
# cleanup, which takes at most 3 minutes more (ctest gives it 2400 s). Each phase is
# bounded with timeout(1) and timed. The project name is unique, the published ports are
# any free ones, and `down -v` runs on every exit.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
compose_file="$root/deploy/docker-compose.yml"

if ! timeout 20 docker info >/dev/null 2>&1; then
  echo "compose_smoke: docker is not usable here: skipped"
  exit 77
fi
if timeout 20 docker compose version >/dev/null 2>&1; then
  compose_cmd=(docker compose)
elif command -v docker-compose >/dev/null 2>&1; then
  compose_cmd=(docker-compose)
else
  echo "compose_smoke: neither \`docker compose\` nor docker-compose is installed: skipped"
  exit 77
fi

project="ibr-smoke-$$-$(date +%s)"
work=$(mktemp -d -p "${TMPDIR:-/tmp}" ibr-compose-smoke.XXXXXX)
# Any free host ports, so that a running `docker compose up` does not collide.
export IBR_TRACKER_PORT="" IBR_ORIGIN_PORT=""
export IBR_USER="$(id -u):$(id -g)"
export IBR_OUT="$work/unused"
compose=("${compose_cmd[@]}" -p "$project" -f "$compose_file")

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  if [ "$rc" -ne 0 ]; then
    echo "compose_smoke: FAILED (exit $rc); container logs:" >&2
    timeout 60 "${compose[@]}" logs --no-color --tail 40 >&2 || true
  fi
  timeout 120 "${compose[@]}" down -v --remove-orphans \
    >/dev/null 2>&1 || echo "compose_smoke: warning: down -v failed for project $project" >&2
  if [ "${IBR_SMOKE_KEEP:-0}" = 1 ]; then
    echo "compose_smoke: outputs kept in $work"
  else
    rm -rf "$work"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

smoke_name=compose_smoke
smoke_budget_s=${IBR_SMOKE_BUDGET_S:-2150}
# shellcheck source=tests/deploy/smoke_lib.sh
source "$root/tests/deploy/smoke_lib.sh"

phase "base image"
timeout "$(bound 600)" "$root/deploy/build-base-image.sh"
phase_end

# The services name two images, ibr-viewer (scene) and ibr-node (tracker); building
# those two services builds them for all (`compose build` would build each once per
# service, from cache after the first).
phase "compose build"
if [ "${IBR_SMOKE_SKIP_BUILD:-0}" = 1 ] && docker image inspect ibr-node:latest ibr-viewer:latest \
    >/dev/null 2>&1; then
  echo "compose_smoke: IBR_SMOKE_SKIP_BUILD=1: the existing ibr-node and ibr-viewer images"
else
  timeout "$(bound 1800)" "${compose[@]}" build scene tracker
fi
phase_end
for image in ibr-node:latest ibr-viewer:latest; do
  size=$(docker image inspect -f '{{.Size}}' "$image")
  echo "compose_smoke: $image is $(( size / 1000000 )) MB"
done
# The node image runs ibrd, which must not need OpenCV.
linked=$(docker run --rm --entrypoint /bin/sh ibr-node:latest -c 'ldd /usr/local/bin/ibrd') || {
  echo "compose_smoke: cannot run ldd in ibr-node" >&2
  exit 1
}
if grep -q opencv <<<"$linked"; then
  echo "compose_smoke: ibr-node's ibrd links OpenCV" >&2
  exit 1
fi

mode=${IBR_SMOKE_VIEWER:-view}
case "$mode" in
  view) viewer_args=() ;;  # the command of the compose file
  fetch) viewer_args=(--tls /tls/viewer fetch --tracker tracker:7700 --scene-name corridor --all --out /out/fetched) ;;
  *) echo "compose_smoke: IBR_SMOKE_VIEWER must be view or fetch" >&2; exit 2 ;;
esac
if [ "$mode" = view ]; then
  echo "compose_smoke: viewer: the compose file's command (ibr view)"
else
  echo "compose_smoke: viewer: ibr ${viewer_args[*]}"
fi

phase "up (scene, swarm)"
timeout "$(bound 300)" "${compose[@]}" up -d tracker origin peer0 peer1 peer2
phase_end

phase "wait healthy"
services=(tracker origin peer0 peer1 peer2)
deadline=$(( $(date +%s) + 120 ))
while :; do
  pending=()
  for s in "${services[@]}"; do
    id=$(timeout "$(bound 30)" "${compose[@]}" ps -q "$s")
    status=$(docker inspect -f '{{if .State.Health}}{{.State.Health.Status}}{{else}}{{.State.Status}}{{end}}' "$id" 2>/dev/null || echo missing)
    if [ "$status" = unhealthy ] || [ "$status" = exited ] || [ "$status" = missing ]; then
      echo "compose_smoke: $s is $status" >&2
      exit 1
    fi
    [ "$status" = healthy ] || pending+=("$s:$status")
  done
  [ ${#pending[@]} -eq 0 ] && break
  if [ "$(date +%s)" -ge "$deadline" ]; then
    echo "compose_smoke: not healthy after 120 s: ${pending[*]}" >&2
    exit 1
  fi
  sleep 1
done
phase_end

# The published tracker port answers grpc.health.v1 from the host side too.
tracker_port=$(timeout "$(bound 30)" "${compose[@]}" port tracker 7700 | sed 's/.*://')
# Over TLS, as the viewer (the identities are in the project's `tls` volume).
timeout "$(bound 30)" docker run --rm --network host -v "${project}_tls:/tls:ro" \
  ibr-node:latest --tls /tls/viewer health "127.0.0.1:$tracker_port"
echo "compose_smoke: tracker SERVING on published 127.0.0.1:$tracker_port"

# Runs the viewer into $work/$1 (it must exit 0 and leave files there).
run_viewer() {
  local out="$work/$1"
  mkdir -p "$out"
  IBR_OUT="$out" timeout "$(bound 300)" "${compose[@]}" run --rm -T --no-deps viewer ${viewer_args[@]+"${viewer_args[@]}"}
  local files
  files=$(find "$out" -type f | wc -l)
  if [ "$files" -eq 0 ]; then
    echo "compose_smoke: the viewer wrote nothing into $out" >&2
    exit 1
  fi
  if [ "$mode" = fetch ] && [ "$files" -ne 16 ]; then
    echo "compose_smoke: fetched $files files, the corridor has 16 images" >&2
    exit 1
  fi
  echo "compose_smoke: viewer wrote $files files into $out"
}

phase "viewer, full swarm"
run_viewer run1
phase_end

phase "kill peer1"
timeout "$(bound 60)" "${compose[@]}" kill peer1
phase_end

# Right after the SIGKILL: the tracker still lists peer1 until its lease runs out, so
# the viewer meets a dead source and has to go to the other replicas or the origin.
phase "viewer, peer1 killed"
run_viewer run2
phase_end

if [ "$mode" = fetch ]; then
  diff -r "$work/run1" "$work/run2" >/dev/null || { echo "compose_smoke: runs differ" >&2; exit 1; }
fi

phase "down -v"
timeout "$(bound 120)" "${compose[@]}" down -v --remove-orphans
phase_end

print_timings
echo "compose_smoke: PASS (viewer: $mode)"
