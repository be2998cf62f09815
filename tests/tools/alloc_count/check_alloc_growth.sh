#!/bin/sh
# Heap allocations of `handcap bench` counted from outside the process (the
# LD_PRELOAD shim beside this script), for two replay lengths with the same
# pre-render: the difference is what the hot path allocates per frame, which
# must stay below MAX_EXTRA in total (a constant, not a rate: 0 per frame is
# the design, docs/pipeline.md).
#
#   check_alloc_growth.sh HANDCAP SHIM FRAMES_SHORT FRAMES_LONG MAX_EXTRA
#
# Both frame counts must be multiples of --rendered (60): bench then replays
# exactly that many (it plays whole back-and-forth passes and otherwise stops
# a few in-flight frames late, e.g. 100007 for --frames 100000).
set -eu
handcap=$1 shim=$2 short=$3 long=$4 max_extra=$5
tmp=$(mktemp -d "${TMPDIR:-/tmp}/handcap-alloc-XXXXXX")
trap 'rm -rf "$tmp"' EXIT

count() {  # frames -> total allocations
  HANDCAP_ALLOC_COUNT_OUT="$tmp/$1.txt" LD_PRELOAD="$shim" \
    "$handcap" -q bench --frames "$1" --fps 0 --rendered 60 --json >"$tmp/$1.json"
  grep -q "\"frames\": $1," "$tmp/$1.json" || { echo "bench did not replay $1 frames:"; cat "$tmp/$1.json"; exit 1; }
  awk '$1 == "total" { print $2 }' "$tmp/$1.txt"
}

a=$(count "$short")
b=$(count "$long")
echo "allocations: $a for $short frames, $b for $long frames (counts: $tmp/*.txt)"
cat "$tmp/$long.txt"
# The shim must have seen the process at all (start-up alone allocates thousands).
[ "$a" -gt 1000 ] || { echo "FAIL: the shim counted only $a allocations"; exit 1; }
extra=$((b - a))
per_frame_milli=$((extra * 1000 / (long - short)))
echo "extra for $((long - short)) more frames: $extra ($per_frame_milli per 1000 frames)"
if [ "$extra" -gt "$max_extra" ]; then
  echo "FAIL: allocations grow with the number of frames (limit $max_extra)"
  exit 1
fi
