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
echo "== a fresh recording of evaluation world 2 (pebble-pavement path beside grass), at night"
$WB simulate env2 --lighting night --duration 10 --seed 7 --out "$OUT/env2_night.mcap" --force
$WB inspect "$OUT/env2_night.mcap"
