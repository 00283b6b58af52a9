#!/usr/bin/env bash
# Installs grpcurl, the command-line gRPC client used to poke at a running
# tracker or peer (every ibr server serves reflection and grpc.health.v1.Health;
# see docs/p2p.md) and by tests/net/grpcurl_test.sh.
#
# Builds it from source with `go install` through the Go module proxy, so it
# needs Go (found on PATH or at /usr/local/go/bin/go) and network access to the
# proxy only. The binary goes to ${GRPCURL_DIR:-/usr/local/bin}/grpcurl.
# Idempotent: skipped when that binary already reports the wanted version.
#
# Environment:
#   GRPCURL_DIR      where to put the binary (default /usr/local/bin)
#   GRPCURL_VERSION  version to install (default v1.9.3; v1.8.9 is tried if
#                    the default does not build with this Go)
#   GO               the go binary to use (default: go on PATH, else
#                    /usr/local/go/bin/go)
set -euo pipefail
# shellcheck source=tools/go-install.sh
source "$(dirname "${BASH_SOURCE[0]}")/go-install.sh"

dir="${GRPCURL_DIR:-/usr/local/bin}"
version="${GRPCURL_VERSION:-v1.9.3}"
fallback="v1.8.9"
bin="$dir/grpcurl"

# The version of an installed grpcurl. `grpcurl -version` prints "grpcurl
# v1.9.3" when built by this script (which stamps main.version); a plain
# `go install` leaves "dev build <no version set>", so fall back to the module
# version Go recorded in the binary.
installed_version() {
  [ -x "$1" ] || return 0
  local v
  v="$("$1" -version 2>&1 | awk '{print $2; exit}')"
  if [[ "$v" != v* ]] && [ -n "${go:-}" ]; then
    v="$("$go" version -m "$1" 2>/dev/null | awk '$1 == "mod" {print $3; exit}')"
  fi
  echo "$v"
}

find_go

have="$(installed_version "$bin")"
if [ "$have" = "$version" ] || { [ -z "${GRPCURL_VERSION:-}" ] && [ "$have" = "$fallback" ]; }; then
  echo "install-grpcurl: $bin is already $have"
  exit 0
fi

prepare_go_install install-grpcurl "$dir" GRPCURL_DIR

install_one() {
  echo "install-grpcurl: $("$go" version); building grpcurl $1 into $dir"
  GOBIN="$dir" "$go" install -ldflags "-X main.version=$1" \
    "github.com/fullstorydev/grpcurl/cmd/grpcurl@$1"
}

start=$SECONDS
if ! install_one "$version"; then
  if [ -n "${GRPCURL_VERSION:-}" ] || [ "$version" = "$fallback" ]; then
    echo "install-grpcurl: go install of grpcurl $version failed" >&2
    exit 1
  fi
  echo "install-grpcurl: $version failed to build; trying $fallback" >&2
  install_one "$fallback"
fi

echo "install-grpcurl: installed $bin ($(installed_version "$bin")) in $((SECONDS - start)) s"
