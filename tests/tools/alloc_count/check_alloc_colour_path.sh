#!/bin/sh
# The colour path of `handcap bench --source` (frames decoded into memory as
# RGB, the hand networks in the pipeline, the real-scene edge stage) must not
# allocate per frame either: check_alloc_growth.sh on frames of a synthetic
# sequence written by `handcap synth` (real footage is not in the repository;
# on the development set the same check reads TI1K clips, docs/pipeline.md).
#   check_alloc_colour_path.sh HANDCAP SHIM
set -eu
handcap=$1 shim=$2
tmp=$(mktemp -d "${TMPDIR:-/tmp}/handcap-alloc-colour-XXXXXX")
trap 'rm -rf "$tmp"' EXIT
"$handcap" -q synth "$tmp/seq" --frames 60 --size 320x240
sh "$(dirname "$0")/check_alloc_growth.sh" "$handcap" "$shim" 120 360 20 --source "dir:$tmp/seq/frames/%06d.png"
