#!/usr/bin/env python3
"""Compare `usanet bench render --dump FILE` hits with Embree (embreex) on the anchor scene.

Usage (anchor venv with embreex; run from the repository root):
    usanet bench render SCENE.glb --poses scene.json --width W --height H --dump /tmp/hits.bin
    python benches/embree_agreement.py /tmp/hits.bin SCENE.glb scene.json W H

Prints one JSON line: hit agreement, same object (Embree geometry id = instance_id - 1, both
in glTF node order), same (object, triangle), and the largest |t difference| (metres).
"""
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / ".." / "shared" / "anchors"))
from raycast_bench import make_rays, read_glb  # noqa: E402


def main():
    dump, glb, poses_json, w, h = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
    from embreex import mesh_construction, rtcore_scene
    meshes = read_glb(glb)
    scene = rtcore_scene.EmbreeScene()
    keep = [mesh_construction.TriangleMesh(scene, v, f.astype(np.int32)) for _, v, f in meshes]
    poses = json.loads(Path(poses_json).read_text())["camera"]["poses"]
    ours = np.fromfile(dump, dtype=np.dtype([("t", "<f4"), ("id", "<u4"), ("tri", "<u4")]))
    ours = ours.reshape(len(poses), w * h)
    n = hit_same = geom_same = prim_same = 0
    max_dt = 0.0
    for k, pose in enumerate(poses):
        o, d = make_rays(pose, w, h)
        r = scene.run(o, d, output=1)
        t = np.where(r["geomID"] >= 0, r["tfar"], 0.0)
        e_hit = r["geomID"] >= 0
        u_hit = ours["tri"][k] != 0xFFFFFFFF
        both = e_hit & u_hit
        n += w * h
        hit_same += int((e_hit == u_hit).sum())
        geom_same += int((r["geomID"][both] == ours["id"][k][both].astype(np.int64) - 1).sum())
        prim_same += int(((r["geomID"][both] == ours["id"][k][both].astype(np.int64) - 1)
                          & (r["primID"][both] == ours["tri"][k][both])).sum())
        if both.any():
            max_dt = max(max_dt, float(np.abs(t[both] - ours["t"][k][both]).max()))
    del keep
    print(json.dumps({"rays": n, "hit_agreement": hit_same / n, "object_agreement": geom_same / n,
                      "object_triangle_agreement": prim_same / n, "max_abs_dt_m": max_dt}))


if __name__ == "__main__":
    main()
