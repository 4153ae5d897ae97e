#!/usr/bin/env bash
# Does the shipped recipe carry over? Tuning world(s) and held-out test worlds (issue 29), with defaults only.
#   experiments/heldout_worlds.sh worlds [OUT]          build every world, its dataset, a geo-disjoint split, the
#                                                      validation GT and the SD heuristic's scores
#   experiments/heldout_worlds.sh train MOD SEED [OUT] [MINUTES]
#                                                      `smart train pipelines/train_small.toml` on the tuning world
#                                                      with only --modality / --seed / --max-minutes (one thread),
#                                                      then plain `smart calibrate` and `smart predict` on every
#                                                      world's validation split, and `smart eval`
#   python experiments/heldout_table.py OUT           the table (tuning and test worlds apart)
# World 11 is the tuning world every piece of the recipe was chosen on (1.6 km, 1,200 scenarios, its OSM rewritten
# with the real_sample profile as in experiments/osm_real_rows.sh). The test worlds (seeds 101-103, other sizes,
# real_sample OSM from the start, as a new user would make them) were never used to choose anything.
set -euo pipefail
SMART=$(pwd)/.venv/bin/smart
WORLDS="tune11:11:1600:1200 test101:101:1200:600 test102:102:1400:800 test103:103:1000:500"

build_world() {  # OUT NAME SEED SIZE SCENARIOS
  local OUT=$1 NAME=$2 SEED=$3 SIZE=$4 N=$5 W=$1/$2
  mkdir -p "$W"
  if [ ! -f "$W/world/world.json" ]; then
    if [ "${NAME#tune}" != "$NAME" ]; then  # the tuning world as the ablations made it: light OSM, then rewritten
      $SMART sim city --seed "$SEED" --size-m "$SIZE" --scenarios "$N" --out "$W/world" > "$W/world.log"
      $SMART sim osm "$W/world" --osm-profile real_sample >> "$W/world.log"
    else
      $SMART sim city --seed "$SEED" --size-m "$SIZE" --scenarios "$N" --osm-profile real_sample --out "$W/world" \
        > "$W/world.log"
    fi
  fi
  [ -f "$W/ds/manifest.json" ] || (cd "$W/world" && $SMART dataset build pipeline.toml --out ../ds --no-preview \
    --workers 2) 2> "$W/build.log"
  [ -f "$W/ds/splits.json" ] || $SMART dataset split "$W/ds" --geo-disjoint --cell-m 400 --val 0.25 \
    --out "$W/ds/splits.json" > "$W/split_report.json"
  [ -f "$W/gt_val.json" ] || $SMART dataset gt "$W/ds" --split val --out "$W/gt_val.json"
  $SMART baseline sd "$W/ds" --split val --out "$W/pred_sd_heuristic.json"
  $SMART eval --gt "$W/gt_val.json" --pred "$W/pred_sd_heuristic.json" --json > "$W/eval_sd_heuristic.json"
}

case ${1:-} in
  worlds)
    OUT=${2:-out/heldout}
    for w in $WORLDS; do IFS=: read -r NAME SEED SIZE N <<< "$w"; build_world "$OUT" "$NAME" "$SEED" "$SIZE" "$N"; done
    ;;
  train)
    MOD=$2 SEED=$3 OUT=${4:-out/heldout} MINUTES=${5:-20}
    RUN=$OUT/run_${MOD}_s$SEED
    OMP_NUM_THREADS=1 $SMART train pipelines/train_small.toml --data "$OUT/tune11/ds" --modality "$MOD" --seed "$SEED" \
      --max-minutes "$MINUTES" --out "$RUN" --overwrite > "$RUN.train.log" 2>&1
    OMP_NUM_THREADS=1 $SMART calibrate "$RUN" --data "$OUT/tune11/ds" 2> "$RUN.calibrate.log"
    for w in $WORLDS; do
      NAME=${w%%:*}
      OMP_NUM_THREADS=1 $SMART predict "$RUN" --data "$OUT/$NAME/ds" --split val --out "$OUT/$NAME/pred_${MOD}_s$SEED.json" \
        --no-progress 2>> "$RUN.predict.log"
      $SMART eval --gt "$OUT/$NAME/gt_val.json" --pred "$OUT/$NAME/pred_${MOD}_s$SEED.json" --json \
        > "$OUT/$NAME/eval_${MOD}_s$SEED.json"
    done
    ;;
  *) echo "usage: $0 worlds [OUT] | train MOD SEED [OUT] [MINUTES]" >&2; exit 2 ;;
esac
