#!/bin/bash
# A/B throughput on a shared machine: a baseline build and this build back to back, in rounds, so
# that their ratio holds under whatever load the machine has. Each round runs, in order:
#   Embree (../shared/anchors/raycast_bench.py, embreex) on the anchor scene,
#   `usanet bench render` of the baseline binary and of this one (primary rays + full frames),
#   and, with BASE_VENV / VENV set, `python python/examples/bench.py` in each venv.
#
# usage: benches/throughput_ab.sh [ROUNDS] [RES] [THREADS]     e.g. benches/throughput_ab.sh 2 128x128 2
# env: BASE_USANET (baseline binary, required), USANET (default target/release/usanet),
#      BASE_VENV, VENV (venvs with the baseline's and this build's wheel; optional),
#      BENCH_ARGS (bench.py arguments, default "--seconds 3 --vec 1 2 8"),
#      ANCHOR_VENV (default ~/.cache/anchors-venv), OUT (anchor scene folder, ~/.cache/anchors-out)
set -euo pipefail
ROUNDS=${1:-2}; RES=${2:-128x128}; T=${3:-2}; W=${RES%x*}; H=${RES#*x}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
NEW=${USANET:-$ROOT/target/release/usanet}
BASE=${BASE_USANET:?set BASE_USANET to the baseline binary}
AV=${ANCHOR_VENV:-$HOME/.cache/anchors-venv}; OUT=${OUT:-$HOME/.cache/anchors-out}
ANCHORS=${ANCHORS:-$ROOT/../shared/anchors}
S=$OUT/scene.glb; J=$OUT/scene.json
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) CPUs; $(date -u +%FT%TZ)"
render() { # NAME BINARY
  "$2" bench render "$S" --poses "$J" --width "$W" --height "$H" --threads "$T" --reps 5 --json |
    python3 -c "import json,sys; d=json.load(sys.stdin); print('$1 $RES t=$T primary', round(d['rays_per_s']/1e6,2), 'M rays/s, full frame', round(d['full_render_rays_per_s']/1e6,2), 'M rays/s')"
}
for r in $(seq "$ROUNDS"); do
  echo "== round $r, load $(cut -d' ' -f1-3 /proc/loadavg)"
  (cd "$ANCHORS" && "$AV/bin/python" raycast_bench.py "$S" --reps 5 --res "$RES" --backends embreex --threads "$T") |
    python3 -c "import json,sys; d=json.load(sys.stdin); r=d['results'][0]; print('embree $RES t=$T', round(r['rays_per_s']/1e6,2), 'M rays/s, others_cpu', r['others_cpu'])"
  render base "$BASE"
  render new "$NEW"
  if [ -n "${BASE_VENV:-}" ] && [ -n "${VENV:-}" ]; then
    for side in base new; do
      v=$BASE_VENV; [ "$side" = new ] && v=$VENV
      echo "-- bench.py ($side), load $(cut -d' ' -f1-3 /proc/loadavg)"
      # From outside the checkout so that the venv's installed package is imported.
      (cd /tmp && "$v/bin/python" "$ROOT/python/examples/bench.py" ${BENCH_ARGS:---seconds 3 --vec 1 2 8})
    done
  fi
done
