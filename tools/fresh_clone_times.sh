#!/usr/bin/env bash
# The newcomer's path, timed: clone the repository into a fresh folder with an empty cargo home
# and target folder, then the README's two commands and the wheel build, each with the number
# of crates it compiled (BENCHMARKS.md, "Build and newcomer time").
#   tools/fresh_clone_times.sh [REPO] [WORKDIR]    (defaults: this checkout, /tmp/usanet-fresh)
set -uo pipefail
repo="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
work="${2:-/tmp/usanet-fresh}"
rm -rf "$work" && mkdir -p "$work"
git clone -q "$repo" "$work/clone" && cd "$work/clone"
export CARGO_HOME="$work/cargo-home"
unset CARGO_TARGET_DIR
export PATH="$HOME/.cargo/bin:$PATH"
log="$work/times.log"
echo "commit $(git rev-parse --short HEAD), $(lscpu | sed -n 's/^Model name: *//p'), start $(date -u +%FT%TZ), load $(cut -d' ' -f1-3 /proc/loadavg)" | tee "$log"
step() { # NAME COMMAND...
    local name="$1" t0 rc; shift
    t0=$(date +%s)
    "$@" > "$work/$name.out" 2>&1; rc=$?
    echo "$name: rc=$rc, $(( $(date +%s) - t0 )) s, compiled $(grep -c '^ *Compiling' "$work/$name.out") crates, load $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$log"
}
step demo cargo run --release --timings -- demo --out demo-report
step test cargo test --release
if command -v maturin > /dev/null; then
    step wheel maturin build --release -m python/Cargo.toml -o "$work/wheels"
fi
echo "timings: $work/clone/target/cargo-timings/cargo-timing.html" | tee -a "$log"
