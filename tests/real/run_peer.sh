#!/bin/bash
# tests/real/run_peer.sh [HANDCAP]
#   Runs the peer, Google MediaPipe Hands (../shared/tools/mediapipe, installed
#   by its setup.sh into $PEER), on every item of the real dev set
#   (../shared/data/real, NOTES.md) and scores each with the peer's score.py
#   and, given the handcap binary, with `handcap eval --labels`. Then prints
#   the tables of docs/real.md (the peer per item; score.py beside handcap).
#   Writes $OUT/<item>/{mp.csv,mp_timing.json,mp_score.json,mp_det.json,handcap_eval.json}
#   ($OUT/serve.log: the peer's server)
#   and the frames it feeds the peer to $FRAMES/<item>/%06d.png (the peer's
#   server reads files below /tmp only). Nothing is written into the repository.
#   Modes: the ti1k clips (frames extracted with ffmpeg) and fingerpose_gif in
#   VIDEO mode, every stills folder in IMAGE mode; 1 hand, 2 for mmpose_panoptic
#   (each of its pictures is labelled twice, once per hand, and tocsv.py keeps
#   the hand nearer the labels; mmpose_panoptic-1hand is the same with 1).
#   fingerpose_stills has no labels: mp.csv only.
# Env: REAL (dev set), PEER (default /tmp/peer-mediapipe), OUT (default
#   /tmp/real-peer), FRAMES (default /tmp/real-frames), PORT (default 8765),
#   RUN_PEER=0 to score the existing mp.csv files again without running the peer.
set -euo pipefail
HERE=$(cd "$(dirname "$0")" && pwd)
REAL=${REAL:-$(cd "$HERE/../../.." && pwd)/shared/data/real}
PEER=${PEER:-/tmp/peer-mediapipe}
OUT=${OUT:-/tmp/real-peer}
FRAMES=${FRAMES:-/tmp/real-frames}
PORT=${PORT:-8765}
RUN_PEER=${RUN_PEER:-1}
HANDCAP=${1:-}
[ -d "$REAL" ] || { echo "run_peer.sh: no dev set at $REAL (set REAL)" >&2; exit 3; }
[ -n "$HANDCAP" ] && { [ -x "$HANDCAP" ] || { echo "run_peer.sh: $HANDCAP is not a program" >&2; exit 2; }; }

# item  frames-source  mode  hands  labels ("-": none)
ITEMS=()
for c in rotation1 translation1 scale1 rotation2; do ITEMS+=("$c ti1k/$c/clip.mp4 VIDEO 1 ti1k/$c/labels.csv"); done
ITEMS+=("fingerpose_gif fingerpose_gif/frames VIDEO 1 fingerpose_gif/labels.csv")
for s in mmpose_freihand mmpose_onehand10k mmpose_interhand26m; do ITEMS+=("$s stills/$s/frames IMAGE 1 stills/$s/labels.csv"); done
ITEMS+=("mmpose_panoptic stills/mmpose_panoptic/frames IMAGE 2 stills/mmpose_panoptic/labels.csv")
ITEMS+=("mmpose_panoptic-1hand stills/mmpose_panoptic/frames IMAGE 1 stills/mmpose_panoptic/labels.csv")
ITEMS+=("fingerpose_stills stills/fingerpose_stills/frames IMAGE 1 -")

if [ "$RUN_PEER" != 0 ]; then
  [ -x "$PEER/mp_item.sh" ] || { echo "run_peer.sh: the peer is not set up in $PEER (run ../shared/tools/mediapipe/setup.sh)" >&2; exit 3; }
  mkdir -p "$OUT"
  (cd "$PEER" && exec python3 serve.py "$PORT") >"$OUT/serve.log" 2>&1 &
  SP=$!
  trap 'kill $SP 2>/dev/null || true' EXIT
  for _ in $(seq 50); do (echo > "/dev/tcp/127.0.0.1/$PORT") 2>/dev/null && break; sleep 0.2; done
  for it in "${ITEMS[@]}"; do
    read -r item src mode hands labels <<<"$it"
    rm -rf "${FRAMES:?}/$item"; mkdir -p "$FRAMES/$item" "$OUT/$item"
    if [ "${src##*.}" = mp4 ]; then
      ffmpeg -v error -i "$REAL/$src" -start_number 0 "$FRAMES/$item/%06d.png"
    else
      cp "$REAL/$src"/*.png "$FRAMES/$item/"
    fi
    lab=(); [ "$labels" != - ] && lab=("$REAL/$labels")
    PORT=$PORT "$PEER/mp_item.sh" "$FRAMES/$item" "$OUT/$item" "$mode" "$hands" "${lab[@]}" >&2
  done
fi

if [ -n "$HANDCAP" ]; then
  for it in "${ITEMS[@]}"; do
    read -r item src mode hands labels <<<"$it"
    [ "$labels" = - ] && continue
    "$HANDCAP" -q eval --labels "$REAL/$labels" "$OUT/$item/mp.csv" --json > "$OUT/$item/handcap_eval.json"
  done
fi

# The tables: the peer per item (frames detected, mean error, PCK, ms per
# detect call, median), then score.py beside handcap on the same files.
python3 - "$OUT" "${ITEMS[@]}" <<'PY'
import json, os, sys
out, items = sys.argv[1], [a.split() for a in sys.argv[2:]]
def f(v, d):
    return '-' if v is None else ('%.*f' % (d, v))
def load(item, name):
    p = os.path.join(out, item, name)
    return json.load(open(p)) if os.path.exists(p) else None
print('| item | mode, hands | frames detected | labelled points | mean error px | PCK@10 | PCK@20 | ms per frame (median) |')
print('|---|---|---|---|---|---|---|---|')
for item, src, mode, hands, labels in items:
    det = load(item, 'mp_det.json')
    sc = (load(item, 'handcap_eval.json') or load(item, 'mp_score.json') or {}) if labels != '-' else {}
    n = sc.get('n_labelled')
    print('| %s | %s, %s | %d/%d | %s | %s | %s | %s | %.1f |' % (
        item, mode, hands, det['frames_with_hand'], det['frames'], '-' if n is None else n,
        f(sc.get('overall_mean_px'), 1), f(sc.get('pck10') if n else None, 2), f(sc.get('pck20') if n else None, 2),
        det['ms_median']))
print()
print('| item | mean px, score.py / handcap | PCK@10 | PCK@20 | points, frames not predicted | per-keypoint means |')
print('|---|---|---|---|---|---|')
for item, src, mode, hands, labels in items:
    a, b = load(item, 'mp_score.json'), load(item, 'handcap_eval.json')
    if labels == '-' or not a or not b:
        continue
    per_b = {k: round(v['mean_px'], 2) for k, v in b['per_keypoint'].items() if v['mean_px'] is not None}
    same = per_b == a['per_keypoint_mean_px']
    print('| %s | %s / %s | %s / %s | %s / %s | %d, %d / %d, %d | %s |' % (
        item, f(a['overall_mean_px'], 2), f(b['overall_mean_px'], 4), f(a['pck10'], 4), f(b['pck10'], 4),
        f(a['pck20'], 4), f(b['pck20'], 4), a['n_predicted_missing'], a['n_frames_missing'],
        b['n_predicted_missing'], b['n_frames_missing'], 'equal' if same else 'DIFFER'))
PY
