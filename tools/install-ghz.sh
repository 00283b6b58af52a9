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
# shellcheck source=tools/go-install.sh
source "$(dirname "${BASH_SOURCE[0]}")/go-install.sh"

dir="${GHZ_DIR:-/usr/local/bin}"
version="${GHZ_VERSION:-v0.93.0}"
bin="$dir/ghz"

find_go
if [ -x "$bin" ]; then
  echo "install-ghz: $bin is already there ($("$bin" --version 2>&1 | head -1))"
  exit 0
fi
prepare_go_install install-ghz "$dir" GHZ_DIR

start=$SECONDS
echo "install-ghz: $("$go" version); building ghz $version into $dir"
GOBIN="$dir" "$go" install "github.com/bojand/ghz/cmd/ghz@$version"
echo "install-ghz: installed $bin in $((SECONDS - start)) s"
