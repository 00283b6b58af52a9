#!/usr/bin/env bash
# `cmake --install` (what `make install` runs) puts `ibr` and `ibrd` into
# PREFIX/bin, and the installed `ibr` runs from the PATH.
#
# Usage: tests/tools/install_test.sh BUILD_DIR
# Exits 0 with "install_test: OK", 1 naming the failed step otherwise.
set -euo pipefail

build=${1:?usage: install_test.sh BUILD_DIR}
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT

fail() { echo "install_test: FAILED: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" >"$prefix/install.log" 2>&1 ||
  fail "cmake --install: $(cat "$prefix/install.log")"
for binary in ibr ibrd; do
  [[ -x "$prefix/bin/$binary" ]] || fail "$prefix/bin/$binary is not installed"
done
version=$(PATH="$prefix/bin:$PATH" ibr --version) || fail "installed ibr --version"
[[ $version =~ ^ibr\ [0-9]+\.[0-9]+\.[0-9]+\ \(git\ [0-9a-f]+\)$ ]] ||
  fail "ibr --version printed '$version'"
PATH="$prefix/bin:$PATH" ibrd --help >/dev/null || fail "installed ibrd --help"
# Nothing but the two binaries: no test, benchmark or library.
others=$(find "$prefix" -type f ! -name install.log ! -path "$prefix/bin/ibr" ! -path "$prefix/bin/ibrd")
[[ -z $others ]] || fail "also installed: $others"
echo "install_test: OK ($version)"
