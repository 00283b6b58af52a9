#!/usr/bin/env bash
# Holds the layering of docs/architecture.md: each folder includes only the
# layers below it, OpenCV stays out of the layers the daemons link, no
# protobuf type reaches render/ or buffer/, tools/ only parses the command
# line (no server, no child process, no class of its own), and the binaries
# that must not link OpenCV or OpenMP do not.
# Usage: layering_test.sh SOURCE_DIR IBRD_BINARY TRACKER_PROBE_BINARY
set -uo pipefail
src=$1 ibrd=$2 tracker_probe=$3
failures=0
fail() { echo "layering: $*"; failures=$((failures + 1)); }

# layer: the layers its files may include from. A file's layer is its
# folder's (render/internal/ is render's); generated code (ibr/v1/*.pb.h,
# grpc/health/...) counts as proto.
declare -A allowed=(
  [common]="common"
  [proto]="common proto"
  [scene]="common scene"
  [scene/io]="common scene scene/io"
  [render]="common scene scene/io render"
  [buffer]="common scene buffer"
  [tracker]="common proto scene tracker"
  [peer]="common proto scene buffer peer"
  [viewer]="common proto scene scene/io render buffer peer viewer"
  [bench]="common proto scene scene/io render buffer tracker peer viewer bench"
  [tools]="common proto scene scene/io render buffer tracker peer viewer bench tools"
)
layer_of() {  # the layer of an include target or a source path
  case $1 in
    ibr/*|grpc/*) echo proto ;;
    scene/io/*) echo scene/io ;;
    *) echo "${1%%/*}" ;;
  esac
}
for file in $(find "$src/common" "$src/proto" "$src/scene" "$src/render" "$src/buffer" \
                   "$src/tracker" "$src/peer" "$src/viewer" "$src/bench" "$src/tools" \
                   -name '*.h' -o -name '*.cc'); do
  rel=${file#"$src/"}
  folder=$(layer_of "$rel")
  may=${allowed[$folder]}
  # Only manifest_proto.{h,cc} converts between scene types and protobuf.
  case $rel in scene/manifest_proto.*) may="$may proto" ;; esac
  while IFS= read -r target; do
    top=$(layer_of "$target")
    [ -n "${allowed[$top]+x}" ] || continue  # not a project header (absl/, ...)
    case " $may " in
      *" $top "*) ;;
      *) fail "$rel includes $target: $folder may include only from $may" ;;
    esac
  done < <(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$file")
done

# OpenCV only in scene/io, render, viewer and tools.
for file in $(find "$src/common" "$src/proto" "$src/scene" "$src/buffer" "$src/tracker" \
                   "$src/peer" -name '*.h' -o -name '*.cc'); do
  case ${file#"$src/"} in scene/io/*) continue ;; esac
  grep -q '#include <opencv2/' "$file" && fail "${file#"$src/"} includes OpenCV"
done

# Protobuf: render/ and buffer/ never see a generated type; in scene/ only
# manifest_proto.{h,cc} does.
for file in $(find "$src/render" "$src/buffer" "$src/scene" -name '*.h' -o -name '*.cc'); do
  rel=${file#"$src/"}
  case $rel in scene/manifest_proto.*) continue ;; esac
  grep -Eq '#include ("[^"]*\.pb\.h"|<google/protobuf/|<grpcpp/)' "$file" &&
    fail "$rel includes protobuf or gRPC code"
done

# tools/ maps flags onto options structs and calls a layer: it starts no
# server and no child process and defines no class (nodes, swarms and
# benchmarks are assembled in the layers that own them).
for file in $(find "$src/tools" -name '*.h' -o -name '*.cc'); do
  rel=${file#"$src/"}
  grep -Eq '#include (<grpcpp/server|<grpcpp/.*server_builder|"common/process\.h")' "$file" &&
    fail "$rel includes a server or process header: tools/ only parses flags"
  grep -Eq '\b(ServerBuilder|StartServer|StartServerProcess|ChildProcess|fork|execv|execvp|posix_spawn|popen)\b' "$file" &&
    fail "$rel starts a server or a child process: tools/ only parses flags"
  grep -Eq '^[[:space:]]*class[[:space:]]+[A-Za-z_][A-Za-z0-9_]*([[:space:]]+final)?[[:space:]]*[:{]' "$file" &&
    fail "$rel defines a class: tools/ only parses flags"
done

# The daemon and the tracker library link no OpenCV and no OpenMP.
for binary in "$ibrd" "$tracker_probe"; do
  linked=$(ldd "$binary") || { fail "ldd $binary failed"; continue; }
  if grep -Eq 'libopencv|libgomp|libomp' <<<"$linked"; then
    fail "$(basename "$binary") links $(grep -Eo 'lib(opencv_[a-z0-9]+|gomp|omp)' <<<"$linked" | sort -u | tr '\n' ' ')"
  fi
done

if [ "$failures" -gt 0 ]; then
  echo "layering: $failures violation(s)"
  exit 1
fi
echo "layering: every include points down, tools/ only parses flags, ibrd and the tracker link" \
  "no OpenCV or OpenMP"
