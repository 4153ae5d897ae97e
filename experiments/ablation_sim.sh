#!/usr/bin/env bash
# The paper's ablation on a simulated world (SD only, satellite only, both) against the SD-only baseline,
# with a geo-disjoint validation split. CPU-sized: smart_tiny, STEPS steps per modality.
#   experiments/ablation_sim.sh [OUT] [STEPS] [MODEL]
set -euo pipefail
OUT=${1:-out/ablation}
STEPS=${2:-400}
MODEL=${3:-smart_tiny}
SMART=.venv/bin/smart
mkdir -p "$OUT"
[ -f "$OUT/world/world.json" ] || $SMART sim city --seed 7 --size-m 900 --scenarios 80 --out "$OUT/world" > "$OUT/world.log"
if [ ! -f "$OUT/ds/manifest.json" ]; then
  (cd "$OUT/world" && ../../../$SMART dataset build pipeline.toml --out ../ds --overwrite --no-preview) 2> "$OUT/build.log"
fi
$SMART dataset split "$OUT/ds" --geo-disjoint --cell-m 250 --val 0.25 --out "$OUT/ds/splits.json" > "$OUT/split_report.json"
$SMART dataset gt "$OUT/ds" --split val --out "$OUT/gt_val.json"
$SMART baseline sd "$OUT/ds" --split val --out "$OUT/pred_sd_baseline.json"
$SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_sd_baseline.json" --json > "$OUT/eval_sd_baseline.json"
for MOD in sd sat both; do
  cat > "$OUT/train_$MOD.toml" <<TOML
[model]
config = "$MODEL"
[model.overrides]
modality = "$MOD"
[train]
batch_size = 4
lr = 1e-3
warmup_steps = 30
max_steps = $STEPS
log_every = 20
ckpt_every = 100000
split = "train"
val_split = ""
TOML
  /usr/bin/time -f "%e s" $SMART train "$OUT/train_$MOD.toml" --data "$OUT/ds" --out "$OUT/run_$MOD" 2> "$OUT/train_$MOD.log"
  $SMART predict "$OUT/run_$MOD" --data "$OUT/ds" --split val --out "$OUT/pred_$MOD.json"
  $SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_$MOD.json" --json > "$OUT/eval_$MOD.json"
done
for f in "$OUT"/eval_*.json; do echo "$(basename "$f" .json): $(python3 -c "import json,sys; d=json.load(open('$f')); print(f\"DET_l {d['DET_l']:.4f}  TOP_ll {d['TOP_ll']:.4f}  frames {d['n_frames']}\")")"; done
