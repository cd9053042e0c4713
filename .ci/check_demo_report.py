#!/usr/bin/env python3
"""Checks a `usanet demo` report folder: the three report files, their sections, the JSON keys,
and that every metric is finite and in range. Usage: check_demo_report.py DIR [--require-all]

--require-all also fails when a stage was skipped (by default a skipped stage only needs a
reason; a failed stage always fails the check). --expect-cached requires the capture and the map
to come from the cache (a rerun with the same inputs)."""
import json
import math
import os
import sys

STAGES = ["scene", "text encoder", "capture", "bias curve", "train map", "map eval", "paths",
          "pictures", "planner eval", "rollout"]
MD_SECTIONS = ["# usanet demo report", "## Summary", "## Stages", "## Capture", "## SDF bias",
               "## Map training", "## Map vs ground truth", "## Paths to the queries",
               "## Planner evaluation", "## Expert rollout", "## Pictures"]
UNIT = ["nav_iou", "nav_iou_planner", "nav_iou_uncorrected", "semantic_top1", "label_hit_rate"]
PLANNER_UNIT = ["success", "spl", "collision_rate"]

errors = []


def check(cond, what):
    if not cond:
        errors.append(what)
    return cond


def finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def in_range(name, v, lo, hi):
    check(finite(v) and lo <= v <= hi, f"{name} = {v!r}, expected a finite number in [{lo}, {hi}]")


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    require_all = "--require-all" in sys.argv
    expect_cached = "--expect-cached" in sys.argv
    if len(args) != 1:
        print(__doc__)
        return 2
    d = args[0]
    for f in ["report.md", "report.html", "report.json"]:
        check(os.path.isfile(os.path.join(d, f)), f"{f} missing")
    if errors:
        return report()
    r = json.load(open(os.path.join(d, "report.json")))
    md = open(os.path.join(d, "report.md")).read()
    html = open(os.path.join(d, "report.html")).read()

    for key in ["usanet_version", "profile", "total_seconds", "stages", "scene", "encoder",
                "capture", "bias", "training", "map_eval", "paths", "planners", "rollout",
                "pictures", "config"]:
        check(key in r, f"report.json: key {key!r} missing")
    in_range("total_seconds", r.get("total_seconds"), 0, 3600)

    names = [s.get("name") for s in r.get("stages", [])]
    check(names == STAGES, f"stages {names}, expected {STAGES}")
    for s in r.get("stages", []):
        st = s.get("status")
        check(st in ("done", "cached", "failed", "skipped"), f"stage {s.get('name')}: status {st!r}")
        check(st != "failed", f"stage {s.get('name')} failed: {s.get('reason')}")
        if st == "skipped":
            check(bool(s.get("reason")), f"stage {s.get('name')} skipped without a reason")
            check(not require_all, f"stage {s.get('name')} skipped: {s.get('reason')}")
        in_range(f"stage {s.get('name')} seconds", s.get("seconds"), 0, 3600)

    if expect_cached:
        for s in r.get("stages", []):
            if s.get("name") in ("capture", "train map"):
                check(s.get("status") == "cached", f"stage {s['name']} is {s.get('status')}, expected cached")
                check(any("reusing" in n for n in s.get("notes", [])), f"stage {s['name']} does not say it reused the cache")

    cap = r.get("capture") or {}
    check(cap.get("frames", 0) > 0, "capture.frames must be > 0")
    check(0 < cap.get("points", 0) <= cap.get("frames", 0) * cap.get("width", 0) * cap.get("height", 0),
          "capture.points must be in (0, frames * width * height]")
    b = r.get("bias") or {}
    in_range("bias.sigma_c_m", b.get("sigma_c_m"), 0, 1)
    in_range("bias.correction_m", b.get("correction_m"), 0, b.get("distance_m", 0))
    t = r.get("training") or {}
    check(t.get("steps", 0) > 0, "training.steps must be > 0")
    if t.get("final_loss") is not None:
        in_range("training.final_loss", t["final_loss"], 0, 1e6)
    e = r.get("map_eval") or {}
    for k in ["sdf_mae_m", "sdf_mae_near_m"]:
        in_range(f"map_eval.{k}", e.get(k), 0, 10)
    for k in UNIT:
        if k == "nav_iou_uncorrected" and e.get(k) is None:
            continue  # needs a second map trained without the correction
        in_range(f"map_eval.{k}", e.get(k), 0, 1)
    for p in r.get("paths") or []:
        in_range(f"paths[{p.get('query')}].length_m", p.get("length_m"), 0, 1000)
        check(isinstance(p.get("success"), bool), "paths[].success must be a bool")
    planners = r.get("planners")
    if planners is not None:
        rows = planners.get("planners", planners) if isinstance(planners, dict) else planners
        items = rows.items() if isinstance(rows, dict) else enumerate(rows if isinstance(rows, list) else [])
        for name, row in items:
            if not isinstance(row, dict):
                continue
            for k in PLANNER_UNIT:
                if row.get(k) is not None:
                    in_range(f"planners[{name}].{k}", row[k], 0, 1)
            for k in ["length_ratio", "collisions_per_m", "plan_time_s"]:
                if row.get(k) is not None:
                    in_range(f"planners[{name}].{k}", row[k], 0, 1e6)
            if row.get("semantic_ratio") is not None:
                in_range(f"planners[{name}].semantic_ratio", row["semantic_ratio"], -1e6, 1e6)
    ro = r.get("rollout")
    if ro is not None:
        check("map" in ro and "oracle" in ro, "rollout: expected a map-based and an oracle rollout")
        for which in ["map", "oracle"]:
            for k in ["success", "spl", "collision_rate", "contact_episode_rate"]:
                in_range(f"rollout.{which}.{k}", (ro.get(which) or {}).get(k), 0, 1)
        check("planning on the USA-Net map" in md, "report.md: summary lacks the map-based rollout")

    for s in MD_SECTIONS:
        check(s in md, f"report.md: section {s!r} missing")
    check("<h2" in html and html.rstrip().endswith("</html>"), "report.html is not a complete page")
    pics = r.get("pictures") or []
    files = [p.get("file") for p in pics]
    for need in ["bias.png", "top_view.png", "sdf_slice.png"]:
        check(need in files, f"picture {need} missing")
    check(any(f and f.startswith("similarity_") for f in files), "no similarity heat map")
    for f in files:
        path = os.path.join(d, f or "")
        ok = check(os.path.isfile(path), f"picture {f} missing on disk")
        if ok:
            check(open(path, "rb").read(8) == b"\x89PNG\r\n\x1a\n", f"{f} is not a PNG")
        check(f"({f})" in md, f"report.md does not show {f}")
        check(f'src="{f}"' in html, f"report.html does not show {f}")
    return report()


def report():
    if errors:
        print("demo report check FAILED:")
        for e in errors:
            print("  -", e)
        return 1
    print("demo report check passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
