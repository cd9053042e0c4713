#!/bin/bash
# usage: cmp.sh RES THREADS [extra configs...]
RES=${1:-160x120}; T=${2:-1}; W=${RES%x*}; H=${RES#*x}
B=~/.cache/sensor-bin/usanet; S=~/.cache/anchors-out/scene.glb; J=~/.cache/anchors-out/scene.json
cd /work/shared/anchors
echo "load $(cut -d' ' -f1-3 /proc/loadavg)"
~/.cache/anchors-venv/bin/python raycast_bench.py $S --reps 5 --res $RES --backends embreex --threads $T 2>&1 | python3 -c "import json,sys; d=json.load(sys.stdin); r=d['results'][0]; print('embree', RES:='$RES', 't=$T', round(r['rays_per_s']/1e6,2), 'others', r['others_cpu'])"
shift 2
for cfg in "$@"; do
  L=${cfg%-*}; Q=${cfg#*-}
  $B bench render $S --poses $J --width $W --height $H --threads $T --layout $L --quality $Q --json | python3 -c "import json,sys; d=json.load(sys.stdin); print('$cfg', '$RES', 't=$T', round(d['rays_per_s']/1e6,2), 'build', round(d['bvh_build_s'],3), 'full', round(d['full_render_rays_per_s']/1e6,2))"
done
