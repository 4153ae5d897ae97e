#!/usr/bin/env bash
# Junction connectors on/off without retraining: the trained runs of experiments/ablation_pieces.sh predicted again
# with `smart predict --junction-connectors` (same checkpoint, same calibrated topology threshold), scored on the
# same geo-disjoint val frames. Writes pred_<row>_conn.json / eval_<row>_conn.json beside the rows' "off" files.
#   experiments/connectors_rows.sh OUT ROW [ROW …]      (OUT: a folder of ablation_pieces.sh; ROW: e.g. sd sat_prop)
# With REAL=1, OUT is a folder of experiments/eval_real_sample.sh and each ROW a run folder (WORLD/run_NAME): the real
# sample's frames are predicted instead of a val split.
set -euo pipefail
OUT=$1; shift
SMART=$(pwd)/.venv/bin/smart
for ROW in "$@"; do
  if [ "${REAL:-0}" = 1 ]; then
    NAME=$(basename "$(dirname "$ROW")")_$(basename "$ROW")_conn; RUN=$ROW; DATA=${SAMPLE:-out/sample}; SPLIT=()
    GT=$OUT/gt_sample.json
  else
    NAME=${ROW}_conn; RUN=$OUT/run_$ROW; DATA=$OUT/ds; SPLIT=(--split val); GT=$OUT/gt_val.json
  fi
  rm -f "$OUT/eval_$NAME.json"
  OMP_NUM_THREADS=1 $SMART predict "$RUN" --data "$DATA" "${SPLIT[@]}" --out "$OUT/pred_$NAME.json" \
    --junction-connectors --workers 0 --no-progress 2> "$OUT/predict_$NAME.log"
  $SMART eval --gt "$GT" --pred "$OUT/pred_$NAME.json" --json > "$OUT/eval_$NAME.json"
  python3 -c "import json; d=json.load(open('$OUT/eval_$NAME.json')); t=d['DET_l_per_threshold']; print(f\"$OUT $NAME: DET_l {d['DET_l']:.4f}  TOP_ll {d['TOP_ll']:.4f}  (AP@1/2/3 m {t['1.0']:.3f}/{t['2.0']:.3f}/{t['3.0']:.3f}, {d['n_frames']} frames)\")"
done
