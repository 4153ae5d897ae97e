#!/usr/bin/env bash
# The ablation rows on a world whose OSM is as poor as the real sample's (issue 13): the world of an earlier
# experiments/ablation_pieces.sh folder, its OSM rewritten with the real_sample profile (smart sim osm; HD map,
# scenarios and imagery unchanged), a new dataset, the SD-only and SD + satellite rows trained again.
#   experiments/osm_real_rows.sh LIGHT_OUT OUT SEED [MINUTES] [ROWS]
#     LIGHT_OUT  an ablation_pieces.sh folder (world/, ds/ with splits.json, gt_val.json, its satellite rows)
#     OUT        the new folder (world/ is a hard-linked copy of LIGHT_OUT/world with the new OSM)
#   TRAIN_SEED=N as in ablation_pieces.sh.
# The satellite-only rows see no SD input: the script checks that every frame's satellite crop, the split and the
# validation ground truth are byte-identical to LIGHT_OUT's and then reuses LIGHT_OUT's satellite-only predictions
# (pred_/eval_ sat_prop*) instead of training them again. Then experiments/osm_fidelity.py on both datasets.
# The figures of the README (2026-12-16):
#   experiments/osm_real_rows.sh out/pieces out/osm11 11 20; experiments/osm_real_rows.sh out/seed23 out/osm23 23 20
#   TRAIN_SEED=1 experiments/osm_real_rows.sh out/pieces out/osm11 11 20   (and out/seed23 out/osm23 23)
#   experiments/connectors_rows.sh out/osm11 sd both_prop ... (junction connectors at prediction)
set -euo pipefail
LIGHT=$1
OUT=$2
SEED=$3
MINUTES=${4:-20}
ROWS=${5:-"sd both_prop"}
SMART=$(pwd)/.venv/bin/smart
PY=$(pwd)/.venv/bin/python
mkdir -p "$OUT"
if [ ! -f "$OUT/world/world.json" ]; then
  cp -al "$LIGHT/world" "$OUT/world"  # hard links: smart sim osm replaces the OSM file and world.json by rename
  $SMART sim osm "$OUT/world" --osm-profile real_sample > "$OUT/osm.log"
fi
if [ ! -f "$OUT/ds/manifest.json" ]; then
  (cd "$OUT/world" && $SMART dataset build pipeline.toml --out ../ds --no-preview --workers 2) 2> "$OUT/build.log"
fi
[ -f "$OUT/ds/splits.json" ] || $SMART dataset split "$OUT/ds" --geo-disjoint --cell-m 400 --val 0.25 \
  --out "$OUT/ds/splits.json" > "$OUT/split_report.json"
[ -f "$OUT/gt_val.json" ] || $SMART dataset gt "$OUT/ds" --split val --out "$OUT/gt_val.json"
cmp -s "$OUT/ds/splits.json" "$LIGHT/ds/splits.json" || { echo "split differs from $LIGHT's" >&2; exit 1; }
cmp -s "$OUT/gt_val.json" "$LIGHT/gt_val.json" || { echo "validation ground truth differs from $LIGHT's" >&2; exit 1; }
$PY - "$OUT/ds" "$LIGHT/ds" <<'PY'
import hashlib, sys
from smartdata.shards.reader import DatasetReader
def crops(folder):
    rows = DatasetReader(folder).iter_rows(columns=["frame_id", "sat_jpeg"])
    return {r["frame_id"]: hashlib.sha256(r["sat_jpeg"]).hexdigest() for r in rows}
if crops(sys.argv[1]) != crops(sys.argv[2]):
    sys.exit(f"satellite crops of {sys.argv[1]} differ from {sys.argv[2]}'s: train the satellite rows again")
PY
for f in "$LIGHT"/pred_sat_prop*.json "$LIGHT"/eval_sat_prop*.json; do cp -p "$f" "$OUT/"; done
ROWS="$ROWS" experiments/ablation_pieces.sh "$OUT" "$MINUTES" "$SEED" smart_small
$PY experiments/osm_fidelity.py "$LIGHT/ds" "$OUT/ds" --split '' --frames 300 | tee "$OUT/osm_fidelity.jsonl"
