# Sourced by tools/install-ghz.sh and tools/install-grpcurl.sh: the Go binary,
# and a private build environment for `go install` through the Go module proxy.

# Sets `go` to $GO, else go on PATH, else /usr/local/go/bin/go; "" if none.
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

# prepare_go_install NAME DIR DIR_VARIABLE: exits 1 with a message naming NAME
# when Go is missing or DIR cannot be written (DIR_VARIABLE is the setting
# that moves it); otherwise creates DIR and builds in a private GOPATH and
# cache unless the caller set them (removed at exit), so that it works as root
# in a bare CI container with no HOME-based Go setup.
prepare_go_install() {
  if [ -z "$go" ] || ! [ -x "$go" ]; then
    echo "$1: Go not found (not on PATH, not at /usr/local/go/bin/go)." >&2
    echo "$1: install Go (https://go.dev/dl/) or set GO=/path/to/go, then rerun." >&2
    exit 1
  fi
  mkdir -p "$2"
  if ! [ -w "$2" ]; then
    echo "$1: cannot write to $2; run as root or set $3" >&2
    exit 1
  fi
  tmp="$(mktemp -d)"
  trap 'chmod -R u+w "$tmp" 2>/dev/null || true; rm -rf "$tmp"' EXIT
  export GOPATH="${GOPATH:-$tmp/gopath}"
  export GOCACHE="${GOCACHE:-$tmp/gocache}"
  export GOFLAGS="${GOFLAGS:--modcacherw}"
  export GOTOOLCHAIN="${GOTOOLCHAIN:-local}"
  export CGO_ENABLED="${CGO_ENABLED:-0}"
}
