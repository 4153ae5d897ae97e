#!/usr/bin/env bash
# The paper's ablation on a simulated world: SD only, satellite only, SD + satellite, against the SD-only
# heuristic baseline, on a geo-disjoint validation split. Every model trains for at most MINUTES of wall
# clock on ONE CPU thread (OMP_NUM_THREADS=1); SD-only and satellite-only run side by side, then SD +
# satellite, so each run has one core of a 2-core machine to itself.
#   experiments/ablation_sim.sh [OUT] [MINUTES] [MODEL]
# Steps per modality are sized from single-thread throughput (smart_small: ≈ 10.8 / 8.0 / 5.5 frames/s for
# sd / sat / both at batch 4) so the cosine schedule ends near the budget; the budget itself is enforced
# by [train] max_minutes. After training, the topology decision threshold is calibrated on 400 training
# frames (`smart calibrate`), never on the validation frames.
set -euo pipefail
OUT=${1:-out/ablation}
MINUTES=${2:-30}
MODEL=${3:-smart_small}
SMART=$(pwd)/.venv/bin/smart
mkdir -p "$OUT"
[ -f "$OUT/world/world.json" ] || $SMART sim city --seed 11 --size-m 1600 --scenarios 1200 --out "$OUT/world" > "$OUT/world.log"
if [ ! -f "$OUT/ds/manifest.json" ]; then
  (cd "$OUT/world" && $SMART dataset build pipeline.toml --out ../ds --no-preview --workers 2) 2> "$OUT/build.log"
fi
$SMART dataset split "$OUT/ds" --geo-disjoint --cell-m 400 --val 0.25 --out "$OUT/ds/splits.json" > "$OUT/split_report.json"
$SMART dataset gt "$OUT/ds" --split val --out "$OUT/gt_val.json"
$SMART baseline sd "$OUT/ds" --split val --out "$OUT/pred_sd_baseline.json"
$SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_sd_baseline.json" --json > "$OUT/eval_sd_baseline.json"

steps() {  # frames/s on one thread × budget / batch, with a 5 % margin
  python3 -c "print(int($1 * $MINUTES * 60 / 4 * 0.95))"
}
run() {
  local MOD=$1 STEPS=$2
  cat > "$OUT/train_$MOD.toml" <<TOML
[model]
config = "$MODEL"
[model.overrides]
modality = "$MOD"
[train]
batch_size = 4
lr = 1e-3
warmup_steps = 50
max_steps = $STEPS
log_every = 20
ckpt_every = 500
split = "train"
val_split = ""
rot180_prob = 0.5
max_minutes = $MINUTES
num_workers = 0
TOML
  OMP_NUM_THREADS=1 /usr/bin/time -f "%e s wall, %M KB peak" $SMART train "$OUT/train_$MOD.toml" --data "$OUT/ds" --out "$OUT/run_$MOD" --overwrite > "$OUT/train_$MOD.log" 2>&1
  OMP_NUM_THREADS=1 $SMART calibrate "$OUT/run_$MOD" --data "$OUT/ds" --split train --frames 400 2> "$OUT/calibrate_$MOD.log"
  OMP_NUM_THREADS=1 $SMART predict "$OUT/run_$MOD" --data "$OUT/ds" --split val --out "$OUT/pred_$MOD.json" > /dev/null
  $SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_$MOD.json" --json > "$OUT/eval_$MOD.json"
}
run sd "$(steps 10)" &
run sat "$(steps 7.5)" &
wait
run both "$(steps 5.3)"
for f in "$OUT"/eval_*.json; do
  python3 -c "import json; d=json.load(open('$f')); t=d['DET_l_per_threshold']; print(f\"$(basename "$f" .json): DET_l {d['DET_l']:.4f}  TOP_ll {d['TOP_ll']:.4f}  (AP@1/2/3 m {t['1.0']:.3f}/{t['2.0']:.3f}/{t['3.0']:.3f}, {d['n_frames']} frames)\")"
done | tee "$OUT/summary.txt"
