#!/usr/bin/env bash
# Prediction-time rows of issue 13 for the dense fields' checks (no retraining), on the folders of
# experiments/ablation_pieces.sh: every ROW's run predicted on the val split with
#   <ROW>_frefine   smart predict --field-refine        (lanes moved onto the offset field, inner ends onto the ends peak)
#   <ROW>_frescore  smart predict --field-rescore 0.5   (scores times the fields' own quality estimate)
# then both with connectors and border snap (experiments/connectors_offline.py, as experiments/axis_snap_rows.sh).
#   experiments/field_rows.sh OUT ROW [ROW …]
set -euo pipefail
SMART=$(pwd)/.venv/bin/smart
OUT=$1; shift
for R in "$@"; do
  for V in "frefine:--field-refine" "frescore:--field-rescore 0.5"; do
    N=${R}_${V%%:*}
    # shellcheck disable=SC2086
    OMP_NUM_THREADS=1 $SMART predict "$OUT/run_$R" --data "$OUT/ds" --split val --out "$OUT/pred_$N.json" --workers 0 \
      --no-progress ${V#*:} 2> "$OUT/predict_$N.log"
    $SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_$N.json" --json > "$OUT/eval_$N.json"
    OMP_NUM_THREADS=1 .venv/bin/python experiments/connectors_offline.py "$OUT/pred_$N.json" "$OUT/pred_${N}_conn_snap.json" \
      --border-snap-m 1.5 > /dev/null
    $SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_${N}_conn_snap.json" --json > "$OUT/eval_${N}_conn_snap.json"
  done
done
