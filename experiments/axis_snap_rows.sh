#!/usr/bin/env bash
# Prediction-time rows of issue 13 on the folders of experiments/ablation_pieces.sh (no retraining):
#   * <row>_paxis: a run trained without trace_axis, predicted with `smart predict --trace-axis`;
#   * <row>_conn, <row>_snap, <row>_conn_snap: a written prediction file with junction connectors, border snap
#     (1.5 m) or both, by experiments/connectors_offline.py (what `smart predict --junction-connectors
#     --border-snap-m 1.5` gives, up to the file's rounding).
#   experiments/axis_snap_rows.sh paxis OUT RUN NAME    RUN predicted into OUT/pred_NAME.json, then its variants
#   experiments/axis_snap_rows.sh post OUT GT ROW [ROW …] the variants of OUT/pred_ROW.json, scored against GT
set -euo pipefail
SMART=$(pwd)/.venv/bin/smart
post() {  # OUT GT ROW
  local OUT=$1 GT=$2 R=$3
  OMP_NUM_THREADS=1 .venv/bin/python experiments/connectors_offline.py "$OUT/pred_$R.json" "$OUT/pred_${R}_conn.json" > /dev/null
  OMP_NUM_THREADS=1 .venv/bin/python experiments/connectors_offline.py "$OUT/pred_$R.json" "$OUT/pred_${R}_snap.json" \
    --no-connectors --border-snap-m 1.5 > /dev/null
  OMP_NUM_THREADS=1 .venv/bin/python experiments/connectors_offline.py "$OUT/pred_$R.json" "$OUT/pred_${R}_conn_snap.json" \
    --border-snap-m 1.5 > /dev/null
  for V in conn snap conn_snap; do
    $SMART eval --gt "$GT" --pred "$OUT/pred_${R}_$V.json" --json > "$OUT/eval_${R}_$V.json"
  done
}
case $1 in
  paxis)
    OUT=$2 RUN=$3 NAME=$4
    OMP_NUM_THREADS=1 $SMART predict "$RUN" --data "$OUT/ds" --split val --out "$OUT/pred_$NAME.json" --workers 0 \
      --no-progress --trace-axis 2> "$OUT/predict_$NAME.log"
    $SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_$NAME.json" --json > "$OUT/eval_$NAME.json"
    post "$OUT" "$OUT/gt_val.json" "$NAME"
    ;;
  post)
    OUT=$2 GT=$3; shift 3
    for R in "$@"; do post "$OUT" "$GT" "$R"; done
    ;;
  *) echo "usage: $0 paxis OUT RUN NAME | post OUT GT ROW [ROW …]" >&2; exit 2 ;;
esac
