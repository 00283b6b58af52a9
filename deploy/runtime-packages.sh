#!/usr/bin/env bash
# Prints the Debian packages that hold the shared libraries a binary names
# (readelf -d: NEEDED, resolved by ldd, owner by dpkg -S), one per line, so that
# a runtime image installs exactly what the link line needs.
#   deploy/runtime-packages.sh /usr/local/bin/ibrd
set -euo pipefail
bin=$1
for lib in $(readelf -d "$bin" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
  path=$(ldd "$bin" | awk -v l="$lib" '$1 == l { print $3 }')
  real=$(readlink -f "$path")
  owner=$(dpkg -S "$real" 2>/dev/null || dpkg -S "${real#/usr}" 2>/dev/null ||
          dpkg -S "$path" 2>/dev/null) ||
    { echo "runtime-packages: no Debian package holds $lib ($path)" >&2; exit 1; }
  echo "$owner" | head -n 1 | cut -d: -f1
done | sort -u
