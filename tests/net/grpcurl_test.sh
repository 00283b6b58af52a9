#!/usr/bin/env bash
# The swarm's gRPC surface as a debugging user sees it with grpcurl: a real
# tracker and origin peer (the `ibr` binary) on loopback, queried through server
# reflection only (no .proto files), checking list, describe, health, the
# Tracker calls and a Fetch whose chunks decode to the image file's bytes (and
# one of a depth map to the depth file's). Over mutual TLS, as a user sets it up:
# a swarm CA, the servers' identities and grpcurl's (a viewer's), and
# `grpcurl -cacert -cert -key`; a plaintext call is refused.
#
# Usage: IBR_BINARY=/path/to/ibr tests/net/grpcurl_test.sh
#   IBR_BINARY  the ibr binary (ctest sets it; default: build/tools/ibr of this
#               checkout)
#   GRPCURL     the grpcurl binary (default: grpcurl on PATH, else
#               /usr/local/bin/grpcurl; tools/install-grpcurl.sh installs it)
# Exits 77 (ctest's SKIP_RETURN_CODE) when grpcurl is not installed, 0 with
# "grpcurl_test: OK" on success, 1 with the failed step named otherwise.
set -euo pipefail

CALL_TIMEOUT=10  # seconds, per grpcurl call
START_TIMEOUT=15 # seconds, per server to write its port file

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
IBR_BINARY="${IBR_BINARY:-$here/../../build/tools/ibr}"

if [ -n "${GRPCURL:-}" ]; then
  grpcurl_bin="$GRPCURL"
elif command -v grpcurl >/dev/null 2>&1; then
  grpcurl_bin="$(command -v grpcurl)"
else
  grpcurl_bin=/usr/local/bin/grpcurl
fi
if ! [ -x "$grpcurl_bin" ]; then
  echo "grpcurl_test: SKIP: grpcurl not found (GRPCURL, PATH, /usr/local/bin);" \
    "install it with tools/install-grpcurl.sh" >&2
  exit 77
fi
if ! [ -x "$IBR_BINARY" ]; then
  echo "grpcurl_test: FAIL: IBR_BINARY=$IBR_BINARY is not an executable" >&2
  exit 1
fi

step="setup"
T="$(mktemp -d "${TMPDIR:-/tmp}/grpcurl_test.XXXXXX")"
pids=()

cleanup() {
  local pid
  for pid in "${pids[@]}"; do
    kill "$pid" 2>/dev/null || true
  done
  for pid in "${pids[@]}"; do
    wait "$pid" 2>/dev/null || true
  done
  [ -n "${KEEP_T:-}" ] && echo "kept $T" >&2 || rm -rf "$T"
}
trap cleanup EXIT
trap 'exit 143' TERM
trap 'exit 130' INT

fail() {
  echo "grpcurl_test: FAIL [$step]: $*" >&2
  local log
  for log in "$T"/*.log; do
    [ -f "$log" ] || continue
    echo "--- last lines of $(basename "$log")" >&2
    tail -n 20 "$log" >&2
  done
  exit 1
}

# grpcurl ADDRESS ARGS...: grpcurl over TLS (as $T/tls/client) against ADDRESS, bounded in time;
# its output (stdout and stderr) goes to $T/out. Fails the step on error.
gc() {
  local addr="$1"
  shift
  local flags=() rest=()
  # Flags (leading -x, and -d/-format/-proto/-import-path with their value) go
  # before the address, the rest after.
  while [ $# -gt 0 ] && [[ "$1" == -* ]]; do
    if [[ "$1" =~ ^-(d|format|proto|import-path)$ ]]; then
      flags+=("$1" "$2")
      shift 2
    else
      flags+=("$1")
      shift
    fi
  done
  rest=("$@")
  if ! timeout "$CALL_TIMEOUT" "$grpcurl_bin" "${tls[@]}" -max-time "$CALL_TIMEOUT" \
      "${flags[@]}" "$addr" "${rest[@]}" >"$T/out" 2>&1; then
    echo "--- grpcurl ${flags[*]} $addr ${rest[*]}:" >&2
    cat "$T/out" >&2
    fail "grpcurl call failed (or ran past ${CALL_TIMEOUT} s)"
  fi
}

# expect PATTERN WHAT: $T/out contains the (grep -E) PATTERN.
expect() {
  if ! grep -Eq -- "$1" "$T/out"; then
    echo "--- output:" >&2
    cat "$T/out" >&2
    fail "expected $2 (pattern: $1)"
  fi
}

# wait_port FILE PID NAME: prints the port once FILE holds one.
wait_port() {
  local file="$1" pid="$2" name="$3" i
  for ((i = 0; i < START_TIMEOUT * 10; i++)); do
    if [ -s "$file" ] && grep -Eq '^[0-9]+$' "$file"; then
      cat "$file"
      return 0
    fi
    kill -0 "$pid" 2>/dev/null || fail "$name exited before writing $file"
    sleep 0.1
  done
  fail "$name wrote no port file within ${START_TIMEOUT} s"
}

# The data fields of a grpcurl -format json stream, each base64-decoded, in
# order, to stdout. grpcurl writes each message as indented JSON with one
# field a line, so plain sed suffices where jq is absent.
chunk_data() {
  if command -v jq >/dev/null 2>&1; then
    jq -r '.data // empty' "$1"
  else
    sed -n 's/^[[:space:]]*"data":[[:space:]]*"\([A-Za-z0-9+/=]*\)",\{0,1\}[[:space:]]*$/\1/p' "$1"
  fi | while IFS= read -r line; do
    printf '%s' "$line" | base64 -d
  done
}

step="scene synth"
"$IBR_BINARY" scene synth --preset corridor --width 160 --height 120 --supersample 1 \
  --out "$T/scene" >"$T/synth.log" 2>&1 || fail "ibr scene synth failed"
step="scene depth"
"$IBR_BINARY" scene depth "$T/scene" >"$T/depth.log" 2>&1 || fail "ibr scene depth failed"
"$IBR_BINARY" scene info --quick "$T/scene" >"$T/info.txt" 2>"$T/info.log" ||
  fail "ibr scene info failed"
scene_id="$(sed -n 's/^scene_id: *\([0-9a-f]\{64\}\)$/\1/p' "$T/info.txt")"
[ -n "$scene_id" ] || fail "no scene_id line in ibr scene info's output"

# The first reference image of scene.json: its "id" and "name" (the manifest is
# pretty-printed, one field a line; "camera_id" does not match "id").
read -r image_id image_name < <(awk '
  /"images": *\[/ { in_images = 1; next }
  in_images && !id && /"id": *[0-9]+/ { gsub(/[^0-9]/, ""); id = $0; next }
  in_images && id && /"name": *"/ { sub(/.*"name": *"/, ""); sub(/".*/, ""); print id, $0; exit }
' "$T/scene/scene.json") || true
[ -n "${image_id:-}" ] && [ -n "${image_name:-}" ] || fail "no image id/name found in scene.json"
image_file="$T/scene/images/$image_name"
[ -f "$image_file" ] || fail "$image_file (image $image_id) does not exist"
image_size="$(wc -c <"$image_file" | tr -d ' ')"

step="swarm identities"
"$IBR_BINARY" swarm init --out "$T/tls/ca" >"$T/swarm.log" 2>&1 || fail "ibr swarm init failed"
for id in tracker:tracker origin:origin client:viewer; do
  "$IBR_BINARY" swarm issue --ca "$T/tls/ca" --name "${id%%:*}" --role "${id##*:}" --localhost \
    --out "$T/tls/${id%%:*}" >>"$T/swarm.log" 2>&1 || fail "ibr swarm issue ${id%%:*} failed"
done
[ "$(stat -c %a "$T/tls/client/node.key")" = 600 ] || fail "node.key is not 0600"
tls=(-cacert "$T/tls/client/ca.crt" -cert "$T/tls/client/node.crt" -key "$T/tls/client/node.key")

step="start tracker"
"$IBR_BINARY" --tls "$T/tls/tracker" tracker --listen 127.0.0.1:0 --port-file "$T/tracker.port" >"$T/tracker.log" 2>&1 &
pids+=($!)
tport="$(wait_port "$T/tracker.port" "${pids[-1]}" tracker)"
tracker="127.0.0.1:$tport"

step="start peer"
# Small chunks, so that the image comes in several and their order matters.
"$IBR_BINARY" --tls "$T/tls/origin" peer --tracker "$tracker" --scene "$T/scene" --origin --peer-id origin \
  --chunk-kib 8 --port-file "$T/peer.port" >"$T/peer.log" 2>&1 &
pids+=($!)
pport="$(wait_port "$T/peer.port" "${pids[-1]}" peer)"
peer="127.0.0.1:$pport"

step="list tracker"
gc "$tracker" list
expect '^ibr\.v1\.Tracker$' "ibr.v1.Tracker among the tracker's services"
expect '^grpc\.health\.v1\.Health$' "grpc.health.v1.Health among the tracker's services"

step="list peer"
gc "$peer" list
expect '^ibr\.v1\.Peer$' "ibr.v1.Peer among the peer's services"
expect '^grpc\.health\.v1\.Health$' "grpc.health.v1.Health among the peer's services"

step="describe ibr.v1.Tracker.GetScene"
gc "$tracker" describe ibr.v1.Tracker.GetScene
expect 'rpc GetScene \( *\.ibr\.v1\.GetSceneRequest *\) returns \( *\.ibr\.v1\.GetSceneResponse *\)' \
  "the GetScene method's signature"

# Reflection describes grpc.health.v1.Health too (ibr compiles its proto in:
# proto/grpc/health/v1/health.proto), so no .proto file is needed here.
step="describe grpc.health.v1.Health"
gc "$tracker" describe grpc.health.v1.Health
expect 'rpc Check' "the Health service's Check method"

# health_check ADDRESS NAME
health_check() {
  gc "$1" grpc.health.v1.Health/Check
  expect '"status": *"SERVING"' "status SERVING from the $2"
}

step="health check tracker"
health_check "$tracker" tracker

step="health check peer"
health_check "$peer" peer

step="ListScenes"
gc "$tracker" -format json ibr.v1.Tracker/ListScenes
expect '"name": *"corridor"' "a scene named corridor"
expect "\"$scene_id\"" "the scene id of ibr scene info ($scene_id)"

step="GetScene by name"
gc "$tracker" -format json -d '{"name":"corridor"}' ibr.v1.Tracker/GetScene
got_id="$(sed -n 's/^  "scene_id": *"\([0-9a-f]*\)".*/\1/p; s/^  "sceneId": *"\([0-9a-f]*\)".*/\1/p' "$T/out" | head -n 1)"
[ "$got_id" = "$scene_id" ] ||
  fail "GetScene returned scene_id '$got_id', ibr scene info says '$scene_id'"
expect "\"$image_name\"" "image $image_name in the manifest"

step="Locate image $image_id"
gc "$tracker" -format json -d "{\"scene_id\":\"$scene_id\",\"image_ids\":[$image_id]}" \
  ibr.v1.Tracker/Locate
expect "\"(image_id|imageId)\": *$image_id\b" "a location for image $image_id"
expect '"(peer_id|peerId)": *"origin"' "the origin among the holders"
expect "\"address\": *\"$peer\"" "the origin's address $peer"
expect '"role": *"ROLE_ORIGIN"' "role ROLE_ORIGIN"

step="Fetch image $image_id"
gc "$peer" -format json -d "{\"scene_id\":\"$scene_id\",\"image_id\":$image_id}" ibr.v1.Peer/Fetch
cp "$T/out" "$T/fetch.json"
chunks="$(grep -c '"data":' "$T/fetch.json" || true)"
[ "$chunks" -ge 2 ] || fail "expected several 8 KiB chunks for $image_size bytes, got $chunks"
expect "\"(total_size|totalSize)\": *\"$image_size\"" "total_size $image_size (a JSON string)"
want="$(sha256sum <"$image_file" | cut -d' ' -f1)"
got="$(chunk_data "$T/fetch.json" | sha256sum | cut -d' ' -f1)"
[ "$got" = "$want" ] ||
  fail "fetched bytes have SHA-256 $got, $image_name has $want ($chunks chunks)"

step="Fetch image $image_id from an offset"
offset=$((image_size / 2 + 7)) # not on a chunk boundary
gc "$peer" -format json \
  -d "{\"scene_id\":\"$scene_id\",\"image_id\":$image_id,\"offset\":$offset}" ibr.v1.Peer/Fetch
cp "$T/out" "$T/resume.json"
expect "\"offset\": *\"$offset\"" "the first chunk at offset $offset"
want="$(tail -c +"$((offset + 1))" "$image_file" | sha256sum | cut -d' ' -f1)"
got="$(chunk_data "$T/resume.json" | sha256sum | cut -d' ' -f1)"
[ "$got" = "$want" ] ||
  fail "bytes fetched from offset $offset have SHA-256 $got, the file's tail has $want"

step="Fetch the depth map of image $image_id"
depth_file="$T/scene/depth/$image_id.png"
[ -f "$depth_file" ] || fail "$depth_file (the depth map of image $image_id) does not exist"
gc "$peer" -format json \
  -d "{\"scene_id\":\"$scene_id\",\"image_id\":$image_id,\"asset\":\"ASSET_DEPTH\"}" \
  ibr.v1.Peer/Fetch
cp "$T/out" "$T/depth.json"
want="$(sha256sum <"$depth_file" | cut -d' ' -f1)"
got="$(chunk_data "$T/depth.json" | sha256sum | cut -d' ' -f1)"
[ "$got" = "$want" ] || fail "fetched depth map has SHA-256 $got, $depth_file has $want"

step="Fetch past the end"
if timeout "$CALL_TIMEOUT" "$grpcurl_bin" "${tls[@]}" -max-time "$CALL_TIMEOUT" \
    -d "{\"scene_id\":\"$scene_id\",\"image_id\":$image_id,\"offset\":$((image_size + 1))}" \
    "$peer" ibr.v1.Peer/Fetch >"$T/out" 2>&1; then
  fail "Fetch at offset $((image_size + 1)) of a $image_size-byte image succeeded"
fi
expect 'OutOfRange|OUT_OF_RANGE' "status OUT_OF_RANGE"

step="plaintext refused"
if timeout "$CALL_TIMEOUT" "$grpcurl_bin" -plaintext -max-time "$CALL_TIMEOUT" \
    "$tracker" list >"$T/out" 2>&1; then
  fail "a plaintext call to the TLS tracker succeeded"
fi

step="write without a client certificate"
if timeout "$CALL_TIMEOUT" "$grpcurl_bin" -cacert "$T/tls/client/ca.crt" -max-time "$CALL_TIMEOUT" \
    -d "{\"scene_id\":\"$scene_id\",\"peer_id\":\"origin\"}" \
    "$tracker" ibr.v1.Tracker/Leave >"$T/out" 2>&1; then
  fail "Leave without a client certificate succeeded"
fi
expect 'Unauthenticated|UNAUTHENTICATED' "status UNAUTHENTICATED"

echo "grpcurl_test: OK"
