#!/usr/bin/env bash
# On/off rows for the pieces meant to make the satellite branch learn (issue 13), on a simulated world with a
# geo-disjoint validation split. Every model trains for at most MINUTES of training time on ONE CPU thread
# (OMP_NUM_THREADS=1, no data-loader worker), two models side by side on a 2-core machine.
#   experiments/ablation_pieces.sh [OUT] [MINUTES] [SEED] [MODEL]
# Rows (name: modality, overrides):
#   sat_base       sat   the schedule of experiments/ablation_sim.sh (cosine over steps sized from the rate)
#   sat_budget     sat   [train] schedule = "budget": cosine over the minutes, ends annealed
#   sat_dense      sat   budget + dense_aux (lane heatmap / direction / offset heads on the stride-4 features)
#   both_dense     both  budget + dense_aux
#   both_budget    both  budget, no dense heads
#   sat_prop       sat   budget + dense_aux + sat_proposals = 48 (lanes traced in the dense fields seed 48 of the
#                        100 queries)
#   both_prop      both  budget + dense_aux + sat_proposals = 48 (64 SD proposals, then 36 traced lanes)
#   sd             sd    budget (the SD-only model; dense heads and satellite proposals need the image)
#   sat_axis       sat   sat_prop + trace_axis (the tracing walks the direction field's axis and orients each lane by
#                        the vote of its cells, so a cell whose direction points backwards no longer breaks the lane)
#   both_axis      both  both_prop + trace_axis
#   sat_reg        sat   sat_axis + register_imagery (each city's imagery offset to the HD map, estimated on the
#                        training split, corrects every crop before the model sees it: imagery_registration.py)
#   both_reg       both  both_axis + register_imagery
#   both_reg48     both  both_reg with num_proposals = 52 (52 SD proposals, then 48 traced lanes: the traced slots of
#                        satellite only)
#   both_reg0      both  both_reg with num_proposals = 0: no SD proposal slots; the SD map enters through the BEV
#                        fusion only (as in the paper), the queries are satellite only's (48 traced + 52 free)
#   both_regf      both  both_reg trained after the SD field was computed over the valid polylines only (the same
#                        model and field, about 10 % more steps in the budget: benchmarks/bench_sd_field.py)
#   sdf            sd    sd trained after the SD field was made compact (the same model, more steps in the budget)
#   sat_q1         sat   sat_reg with quality_scale_m = 1: the score target of a matched lane is exp(−d / 1 m), not
#                        exp(−d / 2 m), so lanes within DET_l's 1 m threshold outrank lanes 1–2 m off
#   both_q1        both  both_regf with quality_scale_m = 1
#   sat_cls4       sat   sat_reg with score_loss_gain = 4: the lane-score loss × 4 (the matching cost unchanged); the
#                        collapsed SD + satellite run's scores barely ranked its lanes better than the traced
#                        proposals' own confidence did
#   both_cls4      both  both_regf with score_loss_gain = 4
#   sdf_cls4       sd    sdf with score_loss_gain = 4
# Rows sat_conn / both_conn (sat_connectors), sat_o2m / both_o2m (one-to-many matching) and both_gap
# (sd_gap_fill_m) were removed with their switches; docs/experiments.md names the commits that run them.
# ROWS="sat_base sat_budget" trains only those rows (two at a time); the summary covers every row trained so far.
# TRAIN_SEED=N trains the rows again with [train] seed = N (weights, batch order, augmentation) as <row>_sN: the
# spread between seeds is the rows' noise.
# Then: calibrate on 400 training frames, predict the validation split, evaluate, and print one line per row.
set -euo pipefail
OUT=${1:-out/pieces}
MINUTES=${2:-10}
SEED=${3:-11}
MODEL=${4:-smart_small}
SMART=$(pwd)/.venv/bin/smart
mkdir -p "$OUT"
[ -f "$OUT/world/world.json" ] || $SMART sim city --seed "$SEED" --size-m 1600 --scenarios 1200 --out "$OUT/world" > "$OUT/world.log"
if [ ! -f "$OUT/ds/manifest.json" ]; then
  (cd "$OUT/world" && $SMART dataset build pipeline.toml --out ../ds --no-preview --workers 2) 2> "$OUT/build.log"
fi
[ -f "$OUT/ds/splits.json" ] || $SMART dataset split "$OUT/ds" --geo-disjoint --cell-m 400 --val 0.25 --out "$OUT/ds/splits.json" > "$OUT/split_report.json"
[ -f "$OUT/gt_val.json" ] || $SMART dataset gt "$OUT/ds" --split val --out "$OUT/gt_val.json"
$SMART baseline sd "$OUT/ds" --split val --out "$OUT/pred_sd_baseline.json"
$SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_sd_baseline.json" --json > "$OUT/eval_sd_baseline.json"

run() {  # NAME MODALITY SCHEDULE STEPS DENSE [SAT_PROPOSALS] [CONNECTORS] [O2M_QUERIES] [TRACE_AXIS] [REGISTER] [SD_PROPOSALS]
  #        [SD_GAP_FILL_M] [QUALITY_SCALE_M] [SCORE_LOSS_GAIN]
  # CONNECTORS, O2M_QUERIES and SD_GAP_FILL_M must stay at false / 0 / 0.0: those switches were removed after they
  # were measured not to help (docs/experiments.md names the commits that still have them).
  local NAME=$1${TRAIN_SEED:+_s$TRAIN_SEED} MOD=$2 SCHEDULE=$3 STEPS=$4 DENSE=$5 SATP=${6:-0} CONN=${7:-false}
  local O2M=${8:-0} AXIS=${9:-false} REG=${10:-false} SDP=${11:-64} GAP=${12:-0.0} QSCALE=${13:-2.0} GAIN=${14:-1.0}
  if [ "$CONN" != false ] || [ "$O2M" != 0 ] || [ "$GAP" != 0.0 ]; then echo "row $NAME: removed switch" >&2; return 1; fi
  rm -f "$OUT/eval_$NAME.json"  # the check after the rows must not see an earlier run's result
  cat > "$OUT/train_$NAME.toml" <<TOML
[model]
config = "$MODEL"
[model.overrides]
modality = "$MOD"
dense_aux = $DENSE
sat_proposals = $SATP
trace_axis = $AXIS
register_imagery = $REG
num_proposals = $SDP
quality_scale_m = $QSCALE
score_loss_gain = $GAIN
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
seed = ${TRAIN_SEED:-0}
max_minutes = $MINUTES
schedule = "$SCHEDULE"
num_workers = 0
[predict]  # plain predictions, as the published rows were made (connectors and snap applied afterwards)
junction_connectors = false
border_snap_m = 0.0
TOML
  OMP_NUM_THREADS=1 /usr/bin/time -f "%e s wall, %M KB peak" $SMART train "$OUT/train_$NAME.toml" --data "$OUT/ds" \
    --out "$OUT/run_$NAME" --overwrite > "$OUT/train_$NAME.log" 2>&1
  OMP_NUM_THREADS=1 $SMART calibrate "$OUT/run_$NAME" --data "$OUT/ds" --split train --frames 400 --workers 0 \
    2> "$OUT/calibrate_$NAME.log"
  OMP_NUM_THREADS=1 $SMART predict "$OUT/run_$NAME" --data "$OUT/ds" --split val --out "$OUT/pred_$NAME.json" \
    --workers 0 --no-progress 2> "$OUT/predict_$NAME.log"
  $SMART eval --gt "$OUT/gt_val.json" --pred "$OUT/pred_$NAME.json" --json > "$OUT/eval_$NAME.json"
}
STEPS_SAT=$(python3 -c "print(int(7.5 * $MINUTES * 60 / 4 * 0.95))")
ROWS=${ROWS:-"sat_base sat_budget sat_dense both_dense"}  # the rows to (re)train, two at a time
row() {
  case $1 in
    sat_base) run sat_base sat steps "$STEPS_SAT" false ;;
    sat_budget) run sat_budget sat budget 1000000 false ;;
    sat_dense) run sat_dense sat budget 1000000 true ;;
    both_dense) run both_dense both budget 1000000 true ;;
    both_budget) run both_budget both budget 1000000 false ;;
    sat_prop) run sat_prop sat budget 1000000 true 48 ;;
    both_prop) run both_prop both budget 1000000 true 48 ;;
    sd) run sd sd budget 1000000 false ;;
    sdf) run sdf sd budget 1000000 false ;;
    sat_axis) run sat_axis sat budget 1000000 true 48 false 0 true ;;
    both_axis) run both_axis both budget 1000000 true 48 false 0 true ;;
    sat_reg) run sat_reg sat budget 1000000 true 48 false 0 true true ;;
    both_reg) run both_reg both budget 1000000 true 48 false 0 true true ;;
    both_reg48) run both_reg48 both budget 1000000 true 48 false 0 true true 52 ;;
    both_reg0) run both_reg0 both budget 1000000 true 48 false 0 true true 0 ;;
    both_regf) run both_regf both budget 1000000 true 48 false 0 true true ;;
    sat_q1) run sat_q1 sat budget 1000000 true 48 false 0 true true 64 0.0 1.0 ;;
    both_q1) run both_q1 both budget 1000000 true 48 false 0 true true 64 0.0 1.0 ;;
    sat_cls4) run sat_cls4 sat budget 1000000 true 48 false 0 true true 64 0.0 2.0 4.0 ;;
    both_cls4) run both_cls4 both budget 1000000 true 48 false 0 true true 64 0.0 2.0 4.0 ;;
    sdf_cls4) run sdf_cls4 sd budget 1000000 false 0 false 0 false false 64 0.0 2.0 4.0 ;;
  esac
}
set -- $ROWS
while [ $# -gt 0 ]; do
  row "$1" &
  if [ $# -gt 1 ]; then row "$2" & shift; fi
  shift
  wait
done
for n in $ROWS; do n=$n${TRAIN_SEED:+_s$TRAIN_SEED}; [ -f "$OUT/eval_$n.json" ] || { echo "row $n failed: see $OUT/train_$n.log" >&2; exit 1; }; done
for f in "$OUT"/eval_*.json; do
  n=$(basename "$f" .json); n=${n#eval_}
  steps=$(python3 -c "import json; r=[json.loads(l) for l in open('$OUT/run_$n/metrics.jsonl')] if '$n' != 'sd_baseline' else []; s=[x['step'] for x in r if 'loss' in x]; print(s[-1] if s else '-')" 2>/dev/null || echo -)
  python3 -c "import json; d=json.load(open('$f')); t=d['DET_l_per_threshold']; print(f\"$n: steps $steps  DET_l {d['DET_l']:.4f}  TOP_ll {d['TOP_ll']:.4f}  (AP@1/2/3 m {t['1.0']:.3f}/{t['2.0']:.3f}/{t['3.0']:.3f}, {d['n_frames']} frames)\")"
done | tee "$OUT/summary.txt"
