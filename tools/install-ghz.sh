#!/usr/bin/env bash
# Installs ghz, the gRPC load generator that `ibr bench tracker` drives
# (https://ghz.sh), with `go install` through the Go module proxy: needs Go
# (on PATH or at /usr/local/go/bin/go) and the proxy only. The binary goes to
# ${GHZ_DIR:-/usr/local/bin}/ghz. Skipped when that binary is already there.
#
# Environment:
#   GHZ_DIR      where to put the binary (default /usr/local/bin)
#   GHZ_VERSION  version to install (default v0.93.0)
#   GO           the go binary (default: go on PATH, else /usr/local/go/bin/go)
set -euo pipefail

dir="${GHZ_DIR:-/usr/local/bin}"
version="${GHZ_VERSION:-v0.93.0}"
bin="$dir/ghz"

if [ -x "$bin" ]; then
  echo "install-ghz: $bin is already there ($("$bin" --version 2>&1 | head -1))"
  exit 0
fi
go="${GO:-}"
if [ -z "$go" ]; then
  if command -v go >/dev/null 2>&1; then
    go="$(command -v go)"
  elif [ -x /usr/local/go/bin/go ]; then
    go=/usr/local/go/bin/go
  fi
fi
if [ -z "$go" ] || ! [ -x "$go" ]; then
  echo "install-ghz: Go not found (not on PATH, not at /usr/local/go/bin/go); set GO=/path/to/go" >&2
  exit 1
fi
mkdir -p "$dir"
if ! [ -w "$dir" ]; then
  echo "install-ghz: cannot write to $dir; run as root or set GHZ_DIR" >&2
  exit 1
fi

# A private GOPATH and cache unless the caller set them: works as root in a
# bare CI container with no HOME-based Go setup.
tmp="$(mktemp -d)"
trap 'chmod -R u+w "$tmp" 2>/dev/null || true; rm -rf "$tmp"' EXIT
export GOPATH="${GOPATH:-$tmp/gopath}"
export GOCACHE="${GOCACHE:-$tmp/gocache}"
export GOFLAGS="${GOFLAGS:--modcacherw}"
export GOTOOLCHAIN="${GOTOOLCHAIN:-local}"
export CGO_ENABLED="${CGO_ENABLED:-0}"

start=$SECONDS
echo "install-ghz: $("$go" version); building ghz $version into $dir"
GOBIN="$dir" "$go" install "github.com/bojand/ghz/cmd/ghz@$version"
echo "install-ghz: installed $bin in $((SECONDS - start)) s"
