"""Baselines on the house splits: the random policy and the expert on the exact scene (the
upper bound), on every episode set ``usanet episodes houses`` wrote (val / test x seen /
synonyms / unseen), with 95 % intervals; writes a Markdown table.

Run with: usanet episodes houses --split val --out episodes/ && usanet episodes houses --split test --out episodes/
          python python/examples/houses_baselines.py --episodes episodes/ --out docs/houses/results.md
Needs:    the ``usanet`` binary (``--usanet PATH``; ``cargo build --release``)
CI runs:  python python/examples/houses_baselines.py --episodes E --limit 4 (a smoke run)

Success gets a Wilson score interval, SPL a normal one (mean +- 1.96 standard errors).
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import subprocess
import tempfile
from pathlib import Path


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of ``k`` successes in ``n`` trials."""
    if n == 0:
        return (0.0, 0.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def mean_interval(xs: list[float], z: float = 1.96) -> tuple[float, float, float]:
    n = len(xs)
    if n == 0:
        return (0.0, 0.0, 0.0)
    m = sum(xs) / n
    sd = math.sqrt(sum((x - m) ** 2 for x in xs) / max(1, n - 1))
    h = z * sd / math.sqrt(n)
    return (m, m - h, m + h)


def limited(path: Path, limit: int, folder: Path) -> Path:
    """``path`` itself, or a copy holding its first ``limit`` episodes."""
    if limit <= 0:
        return path
    with gzip.open(path, "rt") as f:
        data = json.load(f)
    data["episodes"] = data["episodes"][:limit]
    out = folder / path.name
    with gzip.open(out, "wt") as f:
        json.dump(data, f)
    return out


def sized_spec(env: str, size: int, folder: Path) -> Path:
    """A folder holding a copy of the shipped spec ``env`` whose camera is ``size`` pixels
    square (neither policy looks at the frames: a small camera only saves rendering time)."""
    import re

    import usanet

    text = (usanet.shipped_envs_dir() / f"{env}.toml").read_text()
    text = re.sub(r"(?m)^width = \d+", f"width = {size}", text)
    text = re.sub(r"(?m)^height = \d+", f"height = {size}", text)
    out = folder / "envs"
    out.mkdir(exist_ok=True)
    (out / f"{env}.toml").write_text(text)
    return out


def rollout(usanet: str, env: str, envs_dir: Path, policy: str, episodes: Path) -> list[dict]:
    cmd = [usanet, "rollout", "--env", env, "--envs-dir", str(envs_dir), "--policy", policy,
           "--episodes-file", str(episodes), "--json"]
    if policy == "expert":
        cmd.append("--oracle")
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)["rows"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=Path, required=True, help="folder of <split>_<goal split>.json.gz")
    ap.add_argument("--out", type=Path, default=None, help="Markdown table (printed when absent)")
    ap.add_argument("--usanet", default="usanet")
    ap.add_argument("--env", default="LangNavHouses-v0")
    ap.add_argument("--limit", type=int, default=0, help="first N episodes of each set (0: all)")
    ap.add_argument("--size", type=int, default=32, help="camera width = height, pixels")
    args = ap.parse_args()
    lines = [
        "| policy | split | goal split | episodes | success (95 % CI) | SPL (95 % CI) |",
        "|---|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        envs_dir = sized_spec(args.env, args.size, Path(tmp))
        for policy in ("random", "expert"):
            for split in ("val", "test"):
                for goal in ("seen", "synonyms", "unseen"):
                    path = args.episodes / f"{split}_{goal}.json.gz"
                    if not path.exists():
                        continue
                    rows = rollout(args.usanet, args.env, envs_dir, policy, limited(path, args.limit, Path(tmp)))
                    k = sum(bool(r["success"]) for r in rows)
                    lo, hi = wilson(k, len(rows))
                    spl, slo, shi = mean_interval([float(r["spl"]) for r in rows])
                    lines.append(
                        f"| {policy} | {split} | {goal} | {len(rows)} | {k / max(1, len(rows)):.3f} "
                        f"[{lo:.3f}, {hi:.3f}] | {spl:.3f} [{slo:.3f}, {shi:.3f}] |"
                    )
                    print(lines[-1], flush=True)
    table = "\n".join(lines) + "\n"
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    else:
        print(table)


if __name__ == "__main__":
    main()
