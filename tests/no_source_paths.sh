#!/usr/bin/env bash
# No program holds a path into the source or build tree as a string constant: shipped files
# are found at run time (engine/core/resources.hpp). Checks the read-only data of each binary
# (debug information, which names source files, is not program data).
# usage: no_source_paths.sh SOURCE_DIR BUILD_DIR BINARY...
set -euo pipefail
source_dir=$1 build_dir=$2
shift 2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
status=0
for binary in "$@"; do
  objcopy -O binary --only-section=.rodata "$binary" "$work/rodata"
  for tree in "$source_dir/assets" "$source_dir/web" "$source_dir/node_modules" "$build_dir/data"; do
    if grep -aq -- "$tree" "$work/rodata"; then
      echo "$(basename "$binary") holds the path $tree" >&2
      status=1
    fi
  done
  # The detector itself: a string that is there must be found.
  if ! grep -aq -- "shufa" "$work/rodata"; then
    echo "$(basename "$binary"): read no .rodata" >&2
    status=1
  fi
done
[[ $status == 0 ]] && echo "no source or build paths in $# programs"
exit $status
