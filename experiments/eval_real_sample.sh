#!/usr/bin/env bash
# Runs of `python -m experiments.run`, evaluated WITHOUT retraining on the real sample (out/sample from
# `make dataset`: 176 frames of real AV2 HD maps and real OpenStreetMap, imagery rendered by the project from the HD
# maps), beside the SD-only heuristic on the same frames. Every frame of the sample is used (none of it was seen in training: the models
# trained on simulated worlds).
#   experiments/eval_real_sample.sh OUT RUN [RUN …]     (RUN: a run folder, e.g. out/heldout/run_sat_s0)
#   python -m experiments.table out/heldout --real OUT  (their table)
set -euo pipefail
OUT=$1; shift
SAMPLE=${SAMPLE:-out/sample}
SMART=$(pwd)/.venv/bin/smart
mkdir -p "$OUT"
[ -f "$SAMPLE/manifest.json" ] || make dataset
$SMART dataset gt "$SAMPLE" --out "$OUT/gt_sample.json"
$SMART baseline sd "$SAMPLE" --out "$OUT/pred_sd_baseline.json"
$SMART eval --gt "$OUT/gt_sample.json" --pred "$OUT/pred_sd_baseline.json" --json > "$OUT/eval_sd_baseline.json"
for RUN in "$@"; do
  NAME=$(basename "$(dirname "$RUN")")_$(basename "$RUN")
  OMP_NUM_THREADS=1 $SMART predict "$RUN" --data "$SAMPLE" --out "$OUT/pred_$NAME.json" --workers 0 --no-progress \
    2> "$OUT/predict_$NAME.log"
  $SMART eval --gt "$OUT/gt_sample.json" --pred "$OUT/pred_$NAME.json" --json > "$OUT/eval_$NAME.json"
done
for f in "$OUT"/eval_*.json; do
  n=$(basename "$f" .json); n=${n#eval_}
  python3 -c "import json; d=json.load(open('$f')); t=d['DET_l_per_threshold']; print(f\"$n: DET_l {d['DET_l']:.4f}  TOP_ll {d['TOP_ll']:.4f}  (AP@1/2/3 m {t['1.0']:.3f}/{t['2.0']:.3f}/{t['3.0']:.3f}, {d['n_frames']} frames)\")"
done | tee "$OUT/summary.txt"
