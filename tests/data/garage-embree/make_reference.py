#!/usr/bin/env python3
"""Embree reference depth of the webxr garage, for tests/sensor/depth_reference.rs.

usage (numpy, embreex, pillow in a venv):
  usanet capture ../shared/real-scenes/webxr-samples/media/gltf/garage/garage.gltf --out CAP --noise none
  python make_reference.py CAP ../shared/real-scenes/webxr-samples/media/gltf/garage/garage.gltf .

Reads the glTF itself (one mesh node; node TRS applied; glTF Y-up -> usanet Z-up (x, -z, y)),
casts one rtcIntersect1 ray per pixel of the chosen frames' true poses and writes the hit
distance along (1, -(u+0.5-cx)/fx, -(v+0.5-cy)/fy) (= depth along the optical axis) as 16-bit
PNGs in units of 0.2 mm, with frames.json (poses, intrinsics). Frames 38, 102 and 104 are the
three that see most of the garage's floor clutter near (0.45, 0); 0, 100 and 200 are spread
over the scan.
"""
import hashlib, json, os, sys
import numpy as np
from embreex import mesh_construction, rtcore_scene
from PIL import Image

FRAMES = [0, 38, 100, 102, 104, 200]
UNIT_M = 0.0002


def quat_mat(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def load_triangles(path):
    g = json.load(open(path))
    buf = open(os.path.join(os.path.dirname(path), g["buffers"][0]["uri"]), "rb").read()
    dt = {5126: np.float32, 5123: np.uint16, 5121: np.uint8, 5125: np.uint32}
    nc = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

    def acc(i):
        a = g["accessors"][i]
        bv = g["bufferViews"][a["bufferView"]]
        off = bv.get("byteOffset", 0) + a.get("byteOffset", 0)
        return np.frombuffer(buf, dt[a["componentType"]], a["count"] * nc[a["type"]], off
                             ).reshape(a["count"], nc[a["type"]])

    node = [n for n in g["nodes"] if "mesh" in n][0]
    rs = quat_mat(node["rotation"]) * np.array(node["scale"])[None, :]
    t = np.array(node["translation"])
    z_up = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    tris = []
    for p in g["meshes"][node["mesh"]]["primitives"]:
        assert p.get("mode", 4) == 4
        v = acc(p["attributes"]["POSITION"]).astype(np.float64)
        idx = acc(p["indices"]).reshape(-1, 3).astype(np.int64)
        tris.append(((v @ rs.T + t) @ z_up.T)[idx])
    return np.concatenate(tris)


def main():
    cap, scene, out = sys.argv[1:4]
    tris = load_triangles(scene)
    v = tris.reshape(-1, 3).astype(np.float32)
    f = np.arange(len(v), dtype=np.int32).reshape(-1, 3)
    sc = rtcore_scene.EmbreeScene()
    _keep = mesh_construction.TriangleMesh(sc, v, f)
    frames = [json.loads(line) for line in open(os.path.join(cap, "frames.jsonl"))]
    res = []
    for i in FRAMES:
        fr = frames[i]
        k, m = fr["intrinsics"], np.array(fr["world_from_camera_true"])
        w, h = k["width"], k["height"]
        u, vv = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        dc = np.stack([np.ones_like(u), -(u - k["cx"]) / k["fx"], -(vv - k["cy"]) / k["fy"]], -1)
        dw = (dc.reshape(-1, 3) @ m[:3, :3].T).astype(np.float32)
        o = np.broadcast_to(m[:3, 3].astype(np.float32), dw.shape).copy()
        r = sc.run(o, dw, output=1)
        t = np.where(r["geomID"] >= 0, r["tfar"], 0.0)
        q = np.round(t / UNIT_M).astype(np.int64)
        assert q.max() < 65536
        name = f"depth_{i:03d}.png"
        Image.fromarray(q.reshape(h, w).astype(np.uint16)).save(os.path.join(out, name))
        res.append({"frame": i, "depth": name, "intrinsics": k,
                    "world_from_camera": fr["world_from_camera_true"]})
    sha = hashlib.sha256(open(scene, "rb").read() + open(scene[:-5] + ".bin", "rb").read())
    json.dump({"scene": "webxr-samples/media/gltf/garage/garage.gltf",
               "scene_sha256": sha.hexdigest(), "depth_unit_m": UNIT_M,
               "renderer": "Embree 4 (embreex 4.4.0.post1), rtcIntersect1, float32 rays",
               "frames": res}, open(os.path.join(out, "frames.json"), "w"), indent=1)


if __name__ == "__main__":
    main()
