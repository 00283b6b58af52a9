# Sourced by install-grpcurl.sh and install-ghz.sh, which build a Go program with
# `go install` through the Go module proxy.
#
# find_go: sets $go to $GO, else go on PATH, else /usr/local/go/bin/go (empty if none).
# prepare_go_install NAME DIR: checks that $go runs and DIR is writable (exits 1 with a
#   message naming NAME otherwise), then builds in a private GOPATH and cache unless the
#   caller set them, so it works as root in a bare CI container with no HOME-based Go set-up.

find_go() {
  go="${GO:-}"
  if [ -z "$go" ]; then
    if command -v go >/dev/null 2>&1; then
      go="$(command -v go)"
    elif [ -x /usr/local/go/bin/go ]; then
      go=/usr/local/go/bin/go
    fi
  fi
}

prepare_go_install() {
  local name=$1 dir=$2
  if [ -z "$go" ] || ! [ -x "$go" ]; then
    echo "$name: Go not found (not on PATH, not at /usr/local/go/bin/go); set GO=/path/to/go" >&2
    exit 1
  fi
  mkdir -p "$dir"
  if ! [ -w "$dir" ]; then
    echo "$name: cannot write to $dir; run as root or set the directory variable" >&2
    exit 1
  fi
  go_tmp="$(mktemp -d)"
  trap 'chmod -R u+w "$go_tmp" 2>/dev/null || true; rm -rf "$go_tmp"' EXIT
  export GOPATH="${GOPATH:-$go_tmp/gopath}"
  export GOCACHE="${GOCACHE:-$go_tmp/gocache}"
  export GOFLAGS="${GOFLAGS:--modcacherw}"
  export GOTOOLCHAIN="${GOTOOLCHAIN:-local}"
  export CGO_ENABLED="${CGO_ENABLED:-0}"
}
