#!/bin/bash
# The map's train step beside the JAX anchor, in one invocation on the same machine: JAX
# (../shared/anchors/mlp_bench.py: the paper network, batch 4096, 2 threads), then
# `cargo bench -p usanet-benches --bench map -- train_step` (criterion: the paper network and the default hash
# grid, real targets), then JAX again. Prints steps/s and usanet / JAX.
#
# usage: benches/map_vs_jax.sh            env: ANCHOR_VENV (default ~/.cache/anchors-venv, with
#        jax[cpu] and numpy), ANCHORS (default ../shared/anchors), CARGO_TARGET_DIR
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
AV=${ANCHOR_VENV:-$HOME/.cache/anchors-venv}
ANCHORS=${ANCHORS:-$ROOT/../shared/anchors}
TARGET=${CARGO_TARGET_DIR:-$ROOT/target}
echo "machine: $(lscpu | sed -n 's/^Model name: *//p'), $(nproc) CPUs; $(date -u +%FT%TZ); load $(cut -d' ' -f1-3 /proc/loadavg)"
jax() {
  (cd "$ANCHORS" && "$AV/bin/python" mlp_bench.py --threads 2 --steps 60 --warmup 10 --impl jax) |
    python3 -c "import json,sys; d=json.load(sys.stdin); print(d['jax']['steps_per_s'], d['jax']['others_cpu'])"
}
read -r J1 O1 < <(jax)
echo "jax (before): $J1 steps/s, others_cpu $O1"
(cd "$ROOT" && cargo bench -p usanet-benches --bench map -- train_step > /dev/null)
read -r J2 O2 < <(jax)
echo "jax (after):  $J2 steps/s, others_cpu $O2"
python3 - "$TARGET" "$J1" "$J2" <<'PY'
import json, sys
target, j1, j2 = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
jax = (j1 + j2) / 2
print(f"| what | steps/s | / JAX ({jax:.2f}) |\n|---|---|---|")
print(f"| JAX jit, paper network (mean of before / after) | {jax:.2f} | 1.00 |")
for name in ["train_step_positional_4x256", "train_step_hash_grid_3x128"]:
    est = json.load(open(f"{target}/criterion/map_training/{name}/new/estimates.json"))
    sps = 1e9 / est["median"]["point_estimate"]
    print(f"| usanet {name} (criterion median) | {sps:.2f} | {sps / jax:.2f} |")
PY
