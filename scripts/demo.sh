#!/usr/bin/env bash
# The main job on the bundled sample logs. Each stage of the pipeline adds its step here.
set -euo pipefail
OUT=${1:-out/demo}
WB=.venv/bin/workbench
mkdir -p "$OUT"

echo "== the bundled sample recordings"
$WB inspect recordings/*.mcap recordings/*.bag

echo
echo "== one of them in full"
$WB inspect recordings/concrete_day.mcap

echo
echo "== ingest: the known terrains, labeled (one dataset each), and the novel logs as an unlabeled adaptation set"
$WB ingest recordings/concrete_day.mcap --terrain concrete --out "$OUT/concrete" --force
$WB ingest recordings/grass_day.bag --terrain grass --out "$OUT/grass" --force
$WB ingest recordings/marble_rocks_day.mcap --terrain marble_rocks --out "$OUT/marble_rocks" --force
$WB ingest recordings/pebble_pavement_day.mcap recordings/bush_day.mcap recordings/grass_night.mcap \
  recordings/mud_day.mcap --out "$OUT/novel" --jobs 2 --force
$WB info "$OUT/novel"

echo
echo "== train PATERN⁻ on the known terrains (ranking: examples/preferences.toml)"
$WB train "$OUT/concrete" "$OUT/grass" "$OUT/marble_rocks" --preferences examples/preferences.toml \
  --out "$OUT/patern-" --force --quiet
$WB info "$OUT/patern-"

echo
echo "== adapt (PATERN⁺) to the novel logs: which known terrain does each novel one feel like?"
$WB adapt "$OUT/patern-" --known "$OUT/concrete" "$OUT/grass" "$OUT/marble_rocks" --novel "$OUT/novel" \
  --out "$OUT/patern+" --report "$OUT/adaptation.json" --force --quiet

echo
echo "== the mud log in review: PATERN⁺ could not extrapolate it (no_match); its patches sit beside the camera and the"
echo "   summary prints the command that answers for it"
$WB review recordings/mud_day.mcap --model "$OUT/patern+" --out "$OUT/review_mud.rrd" --force

echo
echo "== label: the operator answers for that cluster (novel-4, the mud log): it goes with marble rocks"
$WB label "$OUT/patern+" --cluster novel-4 --as marble_rocks --by "demo operator" --out "$OUT/patern+labeled" \
  --force --quiet

echo
echo "== review in rerun: the novel pebble-pavement log, PATERN⁻ and PATERN⁺ side by side"
$WB review recordings/pebble_pavement_day.mcap --model "$OUT/patern-" --compare "$OUT/patern+" \
  --known "$OUT/concrete" "$OUT/grass" "$OUT/marble_rocks" --out "$OUT/review.rrd" --force

echo
echo "== a fresh recording of evaluation world 2 (pebble-pavement path beside grass), at night"
$WB simulate env2 --lighting night --duration 10 --seed 7 --out "$OUT/env2_night.mcap" --force
$WB inspect "$OUT/env2_night.mcap"

echo
echo "== closed-loop evaluation in the simulated worlds (quick: 1 trial, shorter routes; --paper-tables alone runs the full tables)"
$WB evaluate --paper-tables --quick --model "$OUT/patern-" --known "$OUT/concrete" "$OUT/grass" "$OUT/marble_rocks" \
  --work "$OUT/evaluate-work" --json "$OUT/tables.json" --force

echo
echo "== what the tables show: $(.venv/bin/python scripts/tables_sentence.py "$OUT/tables.json")"
echo
echo "== done. Open the reviews with:  .venv/bin/rerun $OUT/review.rrd $OUT/review_mud.rrd"
