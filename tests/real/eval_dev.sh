#!/usr/bin/env bash
# Runs handcap on every labelled item of the real development set and scores
# it against the human labels with `handcap eval --labels` (docs/real.md):
#   tests/real/eval_dev.sh [HANDCAP] [OUT_DIR] [-- extra track arguments]
# HANDCAP defaults to build/release/handcap, OUT_DIR to /tmp/handcap-real.
# Per item OUT_DIR/ITEM/ holds est.csv (handcap track), raw.csv (handcap
# landmarks: the networks alone; rawj.csv: the built-in hand fitted to them
# frame by frame, clips only), their scores (*.json, steady*.json: the joint
# angles' jitter) and time.txt (the whole process's wall time of `track`).
# Prints one line per item and writes OUT_DIR/summary.tsv. Needs ../shared/data/real beside the repository.
set -euo pipefail
cd "$(dirname "$0")/../.."
H=${1:-build/release/handcap}
OUT=${2:-/tmp/handcap-real}
shift $(( $# >= 2 ? 2 : $# ))
[[ ${1:-} == -- ]] && shift
EXTRA=("$@")
DATA=../shared/data/real
[[ -d $DATA ]] || { echo "eval_dev.sh: no development set at $DATA" >&2; exit 3; }
mkdir -p "$OUT"
printf 'item\tframes\tlabelled_frames\tmissing_frames\tmean_px\tpck10\tpck20\traw_mean_px\traw_pck20\tms_per_frame\tjitter_deg\traw_jitter_deg\n' >"$OUT/summary.tsv"

field() { python3 -c "import json,sys; print(json.load(open(sys.argv[1]))$2)" "$1"; }

score() { # score ITEM LABELS FRAMES
  local item=$1 labels=$2 frames=$3 d=$OUT/$1
  "$H" eval --labels "$labels" "$d/est.csv" --json >"$d/est.json"
  "$H" eval --labels "$labels" "$d/raw.csv" --json >"$d/raw.json"
  # Joint-angle steadiness (clips only): handcap's angles against the
  # built-in hand fitted to the raw keypoints frame by frame.
  local jit=None rawjit=None
  if [[ -f $d/rawj.csv ]]; then
    "$H" eval --steadiness "$d/est.csv" --json >"$d/steady.json"
    "$H" eval --steadiness "$d/rawj.csv" --json >"$d/raw_steady.json"
    jit=$(field "$d/steady.json" "['jitter_deg']")
    rawjit=$(field "$d/raw_steady.json" "['jitter_deg']")
  fi
  local ms
  ms=$(python3 -c "import sys; print('%.2f' % (1000 * float(open(sys.argv[1]).read()) / int(sys.argv[2])))" "$d/time.txt" "$frames")
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$item" "$frames" \
    "$(field "$d/est.json" "['n_frames_labelled']")" "$(field "$d/est.json" "['n_frames_missing']")" \
    "$(field "$d/est.json" "['overall_mean_px']")" "$(field "$d/est.json" "['pck10']")" "$(field "$d/est.json" "['pck20']")" \
    "$(field "$d/raw.json" "['overall_mean_px']")" "$(field "$d/raw.json" "['pck20']")" "$ms" "$jit" "$rawjit" | tee -a "$OUT/summary.tsv"
}

timed() { # timed FILE CMD...: runs CMD, writes its wall seconds to FILE
  local file=$1 t0 t1
  shift
  t0=$(date +%s.%N)
  "$@"
  t1=$(date +%s.%N)
  python3 -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$t0" "$t1" >"$file"
}

for clip in "$DATA"/ti1k/*/; do
  item=ti1k_$(basename "$clip")
  d=$OUT/$item
  mkdir -p "$d"
  timed "$d/time.txt" "$H" -q track --source "file:$clip/clip.mp4" --out "$d/est.csv" "${EXTRA[@]}"
  "$H" -q landmarks "file:$clip/clip.mp4" --out "$d/raw.csv" --joints "$d/rawj.csv"
  score "$item" "$clip/labels.csv" "$(($(wc -l <"$d/est.csv") - 1))"
done
for still in "$DATA"/stills/*/; do
  [[ -f $still/labels.csv ]] || continue
  item=stills_$(basename "$still")
  d=$OUT/$item
  mkdir -p "$d"
  timed "$d/time.txt" "$H" -q track --stills "$still/frames" --out "$d/est.csv" "${EXTRA[@]}"
  # The networks alone, image by image (each its own input).
  echo "frame,kp,u,v" >"$d/raw.csv"
  i=0
  for f in "$still"/frames/*.png; do
    "$H" -q landmarks "dir:$f" --out - | tail -n +2 | sed "s/^0,/$i,/" >>"$d/raw.csv"
    i=$((i + 1))
  done
  score "$item" "$still/labels.csv" "$i"
done
