#!/usr/bin/env bash
# Holds the layering of README's "Architecture": each folder includes only
# the layers below it, OpenCV stays out of the layers the daemons link, no
# protobuf type reaches render/ or buffer/, and the binaries that must not
# link OpenCV or OpenMP do not.
# Usage: layering_test.sh SOURCE_DIR IBRD_BINARY TRACKER_PROBE_BINARY
set -uo pipefail
src=$1 ibrd=$2 tracker_probe=$3
failures=0
fail() { echo "layering: $*"; failures=$((failures + 1)); }

# folder: the project folders its files may include from.
declare -A allowed=(
  [common]="common"
  [proto]="common proto"
  [scene]="common proto scene"
  [scene/io]="common scene scene/io"
  [render]="common scene render"
  [buffer]="common scene buffer"
  [tracker]="common proto scene tracker"
  [peer]="common proto scene buffer peer"
  [viewer]="common proto scene scene/io render buffer peer viewer"
)
project_dirs="common proto scene render buffer tracker peer viewer tools tests"
for folder in "${!allowed[@]}"; do
  for file in $(find "$src/$folder" -maxdepth 1 -name '*.h' -o -maxdepth 1 -name '*.cc'); do
    rel=${file#"$src/"}
    while IFS= read -r target; do
      top=${target%%/*}
      [ "$top" = scene ] && [[ $target == scene/io/* ]] && top=scene/io
      case " $project_dirs scene/io " in *" $top "*) ;; *) continue ;; esac
      case " ${allowed[$folder]} " in
        *" $top "*) ;;
        *) fail "$rel includes $target: $folder may include only from ${allowed[$folder]}" ;;
      esac
    done < <(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$file")
  done
done

# OpenCV only in scene/io, render, viewer and tools.
for folder in common proto scene buffer tracker peer; do
  for file in $(find "$src/$folder" -maxdepth 1 -name '*.h' -o -maxdepth 1 -name '*.cc'); do
    grep -q '#include <opencv2/' "$file" && fail "${file#"$src/"} includes OpenCV"
  done
done

# Protobuf: render/ and buffer/ never see a generated type; in scene/ only
# manifest_proto.{h,cc} does.
for file in $(find "$src/render" "$src/buffer" "$src/scene" -name '*.h' -o -name '*.cc'); do
  rel=${file#"$src/"}
  case $rel in scene/manifest_proto.*) continue ;; esac
  grep -Eq '#include ("[^"]*\.pb\.h"|<google/protobuf/|<grpcpp/)' "$file" &&
    fail "$rel includes protobuf or gRPC code"
done

# The daemon and the tracker library link no OpenCV and no OpenMP.
for binary in "$ibrd" "$tracker_probe"; do
  linked=$(ldd "$binary") || { fail "ldd $binary failed"; continue; }
  if grep -Eq 'libopencv|libgomp' <<<"$linked"; then
    fail "$(basename "$binary") links $(grep -Eo 'lib(opencv_[a-z0-9]+|gomp)' <<<"$linked" | sort -u | tr '\n' ' ')"
  fi
done

if [ "$failures" -gt 0 ]; then
  echo "layering: $failures violation(s)"
  exit 1
fi
echo "layering: every include points down, ibrd and the tracker link no OpenCV or OpenMP"
