#!/usr/bin/env python3
"""Build a small three-room apartment as a GLB with trimesh (held-out test scene).

Written on 2026-12-22 as held-out evaluation material: the object labels are
deliberately NOT the label strings of the project's generated houses. They mix
synonyms of project labels (fridge, tv, couch, counter, bookcase, oven, bin,
bedside table, loveseat) with objects the project has never had (vase, fruit
bowl, aquarium, treadmill, coat rack, umbrella stand, floor fan, guitar, kettle,
houseplant, dog bed, ironing board, trunk, futon, kitchen island).

Conventions (those of the project's glTF loader):
  * glTF is Y-up, metres. The floor is one box 0.05 m thick with its top at y=0;
    walls are 2.5 m high and 0.1 m thick; a ceiling slab sits on top of them.
  * Every object is one node with one mesh; the node's `extras` carry
    {"label": "<label>", "description": "<short description>"}. Structural parts
    are labelled `floor`, `wall` and `ceiling`.
  * Footprint: x in [0, 8], z in [0, 6] (wall centre lines). Kitchen x<3.5, z<2.8;
    bedroom x<3.5, z>2.8; living room x>3.5. Doors (1.2 m gaps) join the living
    room to the kitchen and to the bedroom.

Nothing is random, so the output is byte-for-byte reproducible.
Writes <out> (GLB) and <out>.rooms.json (axis-aligned room boxes in glTF x/z).

Usage:
  python3 tools/trimesh_scene.py --out /tmp/trimesh_apartment.glb
  (add --bake to write world-space vertices with identity node transforms)
Needs: pip install trimesh numpy
"""

import argparse
import json
import math
import struct
import sys
from collections import deque

import numpy as np
import trimesh
from trimesh.visual.material import PBRMaterial

WALL_H = 2.5
WALL_T = 0.1
FLOOR_T = 0.05
SIZE_X, SIZE_Z = 8.0, 6.0
INNER_X = 3.5  # wall between the living room and the kitchen/bedroom
INNER_Z = 2.8  # wall between the kitchen and the bedroom
KITCHEN_DOOR = (0.9, 2.1)  # z-range of the gap in the x=3.5 wall
BEDROOM_DOOR = (3.8, 5.0)

ROBOT_WIDTH = 0.35
CLEARANCE = 0.8  # every object needs this much free space on one side

ROOMS = [
    {"name": "kitchen", "min": [0.0, 0.0], "max": [INNER_X, INNER_Z]},
    {"name": "living room", "min": [INNER_X, 0.0], "max": [SIZE_X, SIZE_Z]},
    {"name": "bedroom", "min": [0.0, INNER_Z], "max": [INNER_X, SIZE_Z]},
]


# --------------------------------------------------------------------------
# primitive helpers: every part is built in the object's local frame, with
# the object's footprint centred on the origin and its base at y = 0.
# --------------------------------------------------------------------------
def box(sx, sy, sz, x=0.0, y=None, z=0.0):
    """Box of size (sx, sy, sz); y is its bottom (default 0)."""
    m = trimesh.creation.box(extents=(sx, sy, sz))
    m.apply_translation((x, (0.0 if y is None else y) + sy / 2.0, z))
    return m


def cyl(r, h, x=0.0, y=0.0, z=0.0, sections=24):
    """Upright cylinder (axis along +Y) of radius r, height h, bottom at y."""
    m = trimesh.creation.cylinder(radius=r, height=h, sections=sections)
    # trimesh cylinders run along Z: turn them to stand along Y
    m.apply_transform(trimesh.transformations.rotation_matrix(-math.pi / 2, (1, 0, 0)))
    m.apply_translation((x, y + h / 2.0, z))
    return m


def ball(r, x=0.0, y=0.0, z=0.0, scale=(1.0, 1.0, 1.0), subdivisions=2):
    """Icosphere of radius r centred at (x, y, z), optionally squashed."""
    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=r)
    m.apply_scale(scale)
    m.apply_translation((x, y, z))
    return m


def join(*parts):
    return trimesh.util.concatenate(list(parts))


# --------------------------------------------------------------------------
# object shapes (local frame; "front" faces +Z before yaw is applied)
# --------------------------------------------------------------------------
def fridge():
    return join(box(0.7, 1.8, 0.7), box(0.03, 0.6, 0.03, x=-0.28, y=1.0, z=0.365))


def counter():
    return join(box(1.7, 0.86, 0.58), box(1.7, 0.04, 0.6, y=0.86))


def oven():
    return join(box(0.6, 0.9, 0.6), box(0.5, 0.02, 0.03, y=0.72, z=0.315))


def kettle():
    return join(cyl(0.08, 0.2), box(0.03, 0.14, 0.05, x=0.1, y=0.04), cyl(0.03, 0.03, y=0.2))


def kitchen_island():
    return join(box(1.2, 0.86, 0.5), box(1.2, 0.04, 0.5, y=0.86))


def fruit_bowl():
    return join(
        cyl(0.15, 0.07),
        ball(0.045, x=-0.05, y=0.1, z=0.0),
        ball(0.045, x=0.05, y=0.1, z=0.03),
        ball(0.04, x=0.01, y=0.1, z=-0.06),
    )


def bin_():
    return join(cyl(0.18, 0.6), cyl(0.19, 0.03, y=0.6))


def coat_rack():
    hooks = [box(0.2, 0.02, 0.02, y=1.6, z=0.0), box(0.02, 0.02, 0.2, y=1.6, x=0.0)]
    return join(cyl(0.25, 0.04), cyl(0.025, 1.75, y=0.04), *hooks)


def umbrella_stand():
    return cyl(0.13, 0.55)


def sofa(width, depth=0.9, seat_h=0.42, back_h=0.85):
    """Generic upholstered seat; back along -Z, seat faces +Z."""
    arm = 0.18
    return join(
        box(width, seat_h, depth),
        box(width, back_h - seat_h, 0.2, y=seat_h, z=-depth / 2 + 0.1),
        box(arm, 0.2, depth, x=-width / 2 + arm / 2, y=seat_h),
        box(arm, 0.2, depth, x=width / 2 - arm / 2, y=seat_h),
    )


def dog_bed():
    # padded base with a raised rim
    rim = trimesh.creation.annulus(r_min=0.27, r_max=0.35, height=0.12, sections=24)
    rim.apply_transform(trimesh.transformations.rotation_matrix(-math.pi / 2, (1, 0, 0)))
    rim.apply_translation((0.0, 0.08 + 0.06, 0.0))
    return join(cyl(0.35, 0.08), cyl(0.27, 0.04, y=0.08), rim)


def floor_fan():
    # base, pole and a vertical fan head facing +Z
    head = trimesh.creation.cylinder(radius=0.25, height=0.12, sections=24)
    head.apply_translation((0.0, 1.0, 0.0))
    return join(cyl(0.2, 0.04), cyl(0.02, 0.75, y=0.04), head)


def houseplant():
    return join(cyl(0.18, 0.35), ball(0.3, y=0.75, scale=(1.0, 1.3, 1.0)))


def aquarium():
    # cabinet stand with a glass tank on it; long axis along X
    return join(box(1.2, 0.7, 0.5), box(1.2, 0.6, 0.45, y=0.7), box(1.22, 0.05, 0.47, y=1.3))


def treadmill():
    # deck along X, uprights and console at the +X end
    return join(
        box(1.8, 0.2, 0.8),
        box(0.05, 1.0, 0.05, x=0.75, y=0.2, z=-0.35),
        box(0.05, 1.0, 0.05, x=0.75, y=0.2, z=0.35),
        box(0.25, 0.15, 0.8, x=0.75, y=1.2),
    )


def guitar():
    # a small A-frame stand with an acoustic guitar leaning in it
    return join(
        box(0.4, 0.04, 0.35),
        box(0.04, 0.35, 0.04, x=0.0, y=0.04, z=-0.12),
        ball(0.18, y=0.42, scale=(1.0, 1.0, 0.28)),
        ball(0.14, y=0.68, scale=(1.0, 1.0, 0.28)),
        box(0.06, 0.45, 0.04, y=0.8),
        box(0.09, 0.16, 0.05, y=1.25),
    )


def bookcase():
    shelves = [box(0.9, 0.02, 0.33, y=h) for h in (0.4, 0.8, 1.2, 1.6)]
    return join(
        box(0.9, 0.02, 0.35),
        box(0.02, 1.9, 0.35, x=-0.44),
        box(0.02, 1.9, 0.35, x=0.44),
        box(0.9, 1.9, 0.02, z=-0.165),
        box(0.9, 0.02, 0.35, y=1.88),
        *shelves,
    )


def tv():
    # pedestal foot, neck and a 1.0 m wide screen facing +Z
    return join(box(0.5, 0.03, 0.3), box(0.08, 0.45, 0.05, y=0.03), box(1.0, 0.6, 0.05, y=0.45))


def trunk():
    return join(box(1.0, 0.4, 0.55), box(1.02, 0.05, 0.57, y=0.4))


def vase():
    return join(cyl(0.07, 0.22), cyl(0.045, 0.08, y=0.22))


def futon():
    # low frame with a thick mattress and a headboard at -X; long axis along X
    return join(box(2.0, 0.2, 1.6), box(1.95, 0.18, 1.55, y=0.2), box(0.05, 0.8, 1.6, x=-0.975))


def bedside_table():
    return join(box(0.45, 0.5, 0.45), box(0.47, 0.04, 0.47, y=0.5))


def ironing_board():
    return join(
        box(0.05, 0.86, 0.3, x=-0.4),
        box(0.05, 0.86, 0.3, x=0.4),
        box(1.2, 0.04, 0.35, y=0.86),
    )


# --------------------------------------------------------------------------
# the layout: (node name, label, description, shape, (x, z) of the footprint
# centre, yaw in degrees about +Y, support node or None, colour)
# --------------------------------------------------------------------------
OBJECTS = [
    # kitchen: x 0..3.5, z 0..2.8, counter run along the z=0 wall
    ("fridge", "fridge", "tall stainless steel fridge-freezer", fridge, (0.45, 0.45), 0, None, (200, 200, 205)),
    ("counter", "counter", "white kitchen counter with a wooden worktop", counter, (1.8, 0.35), 0, None, (235, 235, 230)),
    ("oven", "oven", "freestanding electric oven with a black glass door", oven, (3.05, 0.37), 0, None, (40, 40, 45)),
    ("kettle", "kettle", "red electric kettle", kettle, (1.3, 0.35), 0, "counter", (190, 30, 30)),
    ("kitchen_island", "kitchen island", "small freestanding island with a butcher-block top", kitchen_island, (1.8, 1.85), 0, None, (150, 110, 70)),
    ("fruit_bowl", "fruit bowl", "wooden bowl of apples and oranges", fruit_bowl, (1.8, 1.85), 0, "kitchen_island", (230, 140, 40)),
    ("kitchen_bin", "bin", "stainless steel pedal bin", bin_, (0.35, 2.45), 0, None, (160, 160, 165)),
    # living room: x 3.5..8, z 0..6
    ("coat_rack", "coat rack", "tall wooden coat stand with hooks", coat_rack, (3.85, 0.35), 0, None, (110, 75, 45)),
    ("umbrella_stand", "umbrella stand", "ceramic umbrella stand", umbrella_stand, (4.45, 0.25), 0, None, (60, 90, 140)),
    ("loveseat", "loveseat", "small two-seater in mustard velvet", lambda: sofa(1.4, 0.85), (5.8, 0.475), 0, None, (210, 170, 50)),
    ("dog_bed", "dog bed", "round padded dog bed", dog_bed, (4.5, 1.7), 0, None, (120, 90, 80)),
    ("floor_fan", "floor fan", "standing electric fan", floor_fan, (7.65, 0.4), 90, None, (240, 240, 240)),
    ("houseplant_living", "houseplant", "leafy plant in a terracotta pot", houseplant, (7.6, 1.35), 0, None, (50, 140, 60)),
    ("couch", "couch", "grey three-seater with cushions", lambda: sofa(2.0, 0.9), (7.5, 2.85), -90, None, (120, 120, 130)),
    ("trunk", "trunk", "old wooden storage trunk used as a coffee table", trunk, (5.7, 3.0), 0, None, (130, 85, 50)),
    ("vase", "vase", "blue glass vase", vase, (5.7, 3.0), 0, "trunk", (40, 80, 200)),
    ("aquarium", "aquarium", "fish tank on a black cabinet stand", aquarium, (7.7, 5.3), 90, None, (60, 150, 200)),
    ("treadmill", "treadmill", "electric running machine", treadmill, (6.15, 5.5), 0, None, (30, 30, 30)),
    ("guitar", "guitar", "acoustic guitar on a floor stand", guitar, (4.9, 5.725), 0, None, (190, 120, 60)),
    ("bookcase", "bookcase", "tall open bookcase full of books", bookcase, (4.1, 5.775), 180, None, (170, 130, 90)),
    ("tv", "tv", "flat-screen tv on a pedestal stand", tv, (3.775, 2.95), 90, None, (20, 20, 20)),
    # bedroom: x 0..3.5, z 2.8..6
    ("futon", "futon", "low double futon with a white duvet", futon, (1.05, 4.25), 0, None, (230, 230, 240)),
    ("bedside_table_1", "bedside table", "small oak bedside table", bedside_table, (0.325, 3.1), 0, None, (180, 140, 90)),
    ("bedside_table_2", "bedside table", "small oak bedside table", bedside_table, (0.325, 5.55), 0, None, (180, 140, 90)),
    ("ironing_board", "ironing board", "folding ironing board with a floral cover", ironing_board, (2.75, 3.05), 0, None, (200, 90, 140)),
    ("houseplant_bedroom", "houseplant", "leafy plant in a terracotta pot", houseplant, (3.15, 5.6), 0, None, (50, 140, 60)),
]


def structure():
    """(name, label, description, mesh in world coordinates, colour) for walls etc."""
    parts = []
    h = WALL_H
    t = WALL_T
    parts.append(("floor", "floor", "wooden floor", box(SIZE_X + t, FLOOR_T, SIZE_Z + t, x=SIZE_X / 2, y=-FLOOR_T, z=SIZE_Z / 2), (160, 120, 80)))
    parts.append(("ceiling", "ceiling", "white plaster ceiling", box(SIZE_X + t, FLOOR_T, SIZE_Z + t, x=SIZE_X / 2, y=h, z=SIZE_Z / 2), (245, 245, 245)))

    def wall_x(name, z, x0, x1):  # runs along X at fixed z
        parts.append((name, "wall", "painted wall", box(x1 - x0, h, t, x=(x0 + x1) / 2, z=z), (225, 220, 210)))

    def wall_z(name, x, z0, z1):  # runs along Z at fixed x
        parts.append((name, "wall", "painted wall", box(t, h, z1 - z0, x=x, z=(z0 + z1) / 2), (225, 220, 210)))

    wall_x("wall_south", 0.0, -t / 2, SIZE_X + t / 2)
    wall_x("wall_north", SIZE_Z, -t / 2, SIZE_X + t / 2)
    wall_z("wall_west", 0.0, t / 2, SIZE_Z - t / 2)
    wall_z("wall_east", SIZE_X, t / 2, SIZE_Z - t / 2)
    # x = 3.5 partition with the two doors
    wall_z("wall_partition_1", INNER_X, t / 2, KITCHEN_DOOR[0])
    wall_z("wall_partition_2", INNER_X, KITCHEN_DOOR[1], BEDROOM_DOOR[0])
    wall_z("wall_partition_3", INNER_X, BEDROOM_DOOR[1], SIZE_Z - t / 2)
    # kitchen / bedroom partition (solid: both rooms open onto the living room)
    wall_x("wall_kitchen_bedroom", INNER_Z, t / 2, INNER_X - t / 2)
    return parts


def material(rgb):
    return PBRMaterial(
        baseColorFactor=[rgb[0], rgb[1], rgb[2], 255],
        metallicFactor=0.0,
        roughnessFactor=0.8,
    )


def yaw_matrix(deg):
    return trimesh.transformations.rotation_matrix(math.radians(deg), (0, 1, 0))


def build(bake=False):
    """Returns (scene, records); records are (name, label, world mesh) for checks."""
    scene = trimesh.Scene()
    records = []
    # world positions of objects (needed for stacking)
    tops = {}
    for name, label, desc, mesh, rgb in structure():
        mesh.visual = trimesh.visual.TextureVisuals(material=material(rgb))
        scene.add_geometry(mesh, node_name=name, geom_name=name + "_mesh",
                           metadata={"label": label, "description": desc})
        records.append((name, label, None, mesh))
    for name, label, desc, shape, (x, z), yaw, support, rgb in OBJECTS:
        local = shape()
        local.apply_transform(yaw_matrix(yaw))
        # re-centre the footprint on the origin so (x, z) is the footprint centre
        lo, hi = local.bounds
        local.apply_translation((-(lo[0] + hi[0]) / 2, -lo[1], -(lo[2] + hi[2]) / 2))
        y = 0.0 if support is None else tops[support]
        transform = trimesh.transformations.translation_matrix((x, y, z))
        world = local.copy()
        world.apply_transform(transform)
        tops[name] = float(world.bounds[1][1])
        local.visual = trimesh.visual.TextureVisuals(material=material(rgb))
        meta = {"label": label, "description": desc}
        if bake:
            world.visual = local.visual
            scene.add_geometry(world, node_name=name, geom_name=name + "_mesh", metadata=meta)
        else:
            scene.add_geometry(local, node_name=name, geom_name=name + "_mesh",
                               transform=transform, metadata=meta)
        records.append((name, label, support, world))
    return scene, records


# --------------------------------------------------------------------------
# layout checks (run on every build; the script fails if one is broken)
# --------------------------------------------------------------------------
def footprint(mesh):
    lo, hi = mesh.bounds
    return (lo[0], lo[2], hi[0], hi[2])


def overlaps(a, b, eps=1e-6):
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def check_layout(records):
    errors = []
    objects = [(n, l, s, m) for n, l, s, m in records if l not in ("floor", "wall", "ceiling")]
    walls = [footprint(m) for n, l, s, m in records if l == "wall"]
    by_name = {n: (l, s, m) for n, l, s, m in objects}
    inner = (WALL_T / 2, WALL_T / 2, SIZE_X - WALL_T / 2, SIZE_Z - WALL_T / 2)

    # resting: on the floor (y=0) or exactly on the top of its support
    for n, l, s, m in objects:
        lo, hi = m.bounds
        want = 0.0 if s is None else by_name[s][2].bounds[1][1]
        if abs(lo[1] - want) > 1e-6:
            errors.append(f"{n}: bottom at y={lo[1]:.3f}, expected {want:.3f}")
        if s is not None:
            sf, f = footprint(by_name[s][2]), footprint(m)
            if not (sf[0] <= f[0] and sf[1] <= f[1] and f[2] <= sf[2] and f[3] <= sf[3]):
                errors.append(f"{n}: overhangs its support {s}")
        if hi[1] > WALL_H:
            errors.append(f"{n}: taller than the room")

    # no interpenetration between floor-standing objects, or with walls
    floor_objs = [(n, footprint(m)) for n, l, s, m in objects if s is None]
    for i, (a, fa) in enumerate(floor_objs):
        for b, fb in floor_objs[i + 1:]:
            if overlaps(fa, fb):
                errors.append(f"{a} overlaps {b}")
        for w in walls:
            if overlaps(fa, w):
                errors.append(f"{a} overlaps a wall")

    # approach: a CLEARANCE-deep strip on at least one side, free of walls and
    # other objects (an object's own support and what stands on it excepted)
    def related(a, b):
        return by_name[a][1] == b or by_name[b][1] == a or (
            by_name[a][1] is not None and by_name[a][1] == by_name[b][1])

    for n, l, s, m in objects:
        x0, z0, x1, z1 = footprint(m)
        strips = {
            "-x": (x0 - CLEARANCE, z0, x0, z1), "+x": (x1, z0, x1 + CLEARANCE, z1),
            "-z": (x0, z0 - CLEARANCE, x1, z0), "+z": (x0, z1, x1, z1 + CLEARANCE),
        }
        free = []
        for side, st in strips.items():
            if st[0] < inner[0] - 1e-6 or st[1] < inner[1] - 1e-6 or st[2] > inner[2] + 1e-6 or st[3] > inner[3] + 1e-6:
                continue
            if any(overlaps(st, w) for w in walls):
                continue
            if any(overlaps(st, footprint(om)) for on, ol, os_, om in objects if on != n and not related(n, on)):
                continue
            free.append(side)
        if not free:
            errors.append(f"{n}: no side with {CLEARANCE} m of clearance")

    # reachability for a ROBOT_WIDTH robot on a 5 cm grid: every room and
    # every object must be reachable from the middle of the living room
    res = 0.05
    r = ROBOT_WIDTH / 2
    nx, nz = int(round(SIZE_X / res)), int(round(SIZE_Z / res))
    xs = (np.arange(nx) + 0.5) * res
    zs = (np.arange(nz) + 0.5) * res
    X, Z = np.meshgrid(xs, zs, indexing="ij")
    blocked = (X < inner[0] + r) | (Z < inner[1] + r) | (X > inner[2] - r) | (Z > inner[3] - r)
    for f in walls + [fp for _, fp in floor_objs]:
        blocked |= (X > f[0] - r) & (X < f[2] + r) & (Z > f[1] - r) & (Z < f[3] + r)
    start = (int(6.0 / res), int(4.3 / res))
    if blocked[start]:
        errors.append("start cell blocked")
    seen = np.zeros_like(blocked)
    seen[start] = True
    queue = deque([start])
    while queue:
        i, k = queue.popleft()
        for di, dk in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a, b = i + di, k + dk
            if 0 <= a < nx and 0 <= b < nz and not blocked[a, b] and not seen[a, b]:
                seen[a, b] = True
                queue.append((a, b))
    for room in ROOMS:
        (rx0, rz0), (rx1, rz1) = room["min"], room["max"]
        if not seen[(X > rx0) & (X < rx1) & (Z > rz0) & (Z < rz1)].any():
            errors.append(f"room {room['name']} unreachable")
    reach = 0.5  # the robot must get within this distance of the footprint
    for n, l, s, m in objects:
        x0, z0, x1, z1 = footprint(by_name[s][2] if s else m)
        near = (X > x0 - reach) & (X < x1 + reach) & (Z > z0 - reach) & (Z < z1 + reach)
        if not seen[near].any():
            errors.append(f"{n}: unreachable")
    return errors


def read_glb_json(path):
    """Parse the JSON chunk of a GLB by hand."""
    with open(path, "rb") as f:
        data = f.read()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2 and length == len(data), "not a GLB 2.0 file"
    chunk_len, chunk_type = struct.unpack_from("<I4s", data, 12)
    assert chunk_type == b"JSON", "first chunk is not JSON"
    return json.loads(data[20:20 + chunk_len].decode("utf-8"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="path of the GLB to write")
    ap.add_argument("--bake", action="store_true",
                    help="write world-space vertices and identity node transforms")
    args = ap.parse_args(argv)

    scene, records = build(bake=args.bake)
    errors = check_layout(records)
    if errors:
        for e in errors:
            print("layout error:", e, file=sys.stderr)
        return 1

    data = scene.export(file_type="glb")
    with open(args.out, "wb") as f:
        f.write(data)
    with open(args.out + ".rooms.json", "w") as f:
        json.dump({"rooms": ROOMS}, f, indent=2)
        f.write("\n")

    # verify the extras really made it onto the nodes
    tree = read_glb_json(args.out)
    want = {n: l for n, l, _, _ in records}
    got = {}
    for node in tree.get("nodes", []):
        if "mesh" in node:
            got[node.get("name")] = (node.get("extras") or {}).get("label")
    if got != want:
        print("node extras mismatch:", sorted(set(got.items()) ^ set(want.items())), file=sys.stderr)
        return 1
    labels = sorted({l for n, l, s, m in records if l not in ("floor", "wall", "ceiling")})
    print(f"wrote {args.out} ({len(data)} bytes, {len(got)} mesh nodes, "
          f"{sum(1 for r in records if r[1] not in ('floor', 'wall', 'ceiling'))} objects, "
          f"{len(labels)} labels) and {args.out}.rooms.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
