#!/bin/bash
# Side-by-side primary-ray throughput: Embree (embreex, via ../shared/anchors/raycast_bench.py)
# and `usanet bench render`, same scene, poses and resolution, run back to back.
#
# usage: benches/render_vs_embree.sh RES THREADS [LAYOUT-QUALITY ...]
#   e.g. benches/render_vs_embree.sh 160x120 1 bvh2-medium cwbvh-medium
# env: USANET (binary, default target/release/usanet), VENV (default ~/.cache/anchors-venv),
#      OUT (anchor scene folder, default ~/.cache/anchors-out), ANCHORS (default ../shared/anchors)
set -euo pipefail
RES=${1:-160x120}; T=${2:-1}; W=${RES%x*}; H=${RES#*x}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
B=${USANET:-$ROOT/target/release/usanet}
VENV=${VENV:-$HOME/.cache/anchors-venv}; OUT=${OUT:-$HOME/.cache/anchors-out}
ANCHORS=${ANCHORS:-$ROOT/../shared/anchors}
S=$OUT/scene.glb; J=$OUT/scene.json
shift 2 || true
[ $# -eq 0 ] && set -- bvh2-medium
echo "load $(cut -d' ' -f1-3 /proc/loadavg)"
(cd "$ANCHORS" && "$VENV/bin/python" raycast_bench.py "$S" --reps 5 --res "$RES" --backends embreex --threads "$T") |
  python3 -c "import json,sys; d=json.load(sys.stdin); r=d['results'][0]; print('embree $RES t=$T', round(r['rays_per_s']/1e6,2), 'M rays/s, others_cpu', r['others_cpu'])"
for cfg in "$@"; do
  L=${cfg%-*}; Q=${cfg#*-}
  "$B" bench render "$S" --poses "$J" --width "$W" --height "$H" --threads "$T" --layout "$L" --quality "$Q" --json |
    python3 -c "import json,sys; d=json.load(sys.stdin); print('usanet $cfg $RES t=$T', round(d['rays_per_s']/1e6,2), 'M rays/s, build', round(d['bvh_build_s'],3), 's, full render', round(d['full_render_rays_per_s']/1e6,2), 'M px/s')"
done
