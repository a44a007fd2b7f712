#!/usr/bin/env python3
"""A rendered 3-joint industrial arm as an image set (pybullet, CPU TinyRenderer, no GPU).

    python3 scripts/realistic_arm.py --split dev -o sets/realarm-dev [-n 5000]
    python3 scripts/realistic_arm.py --split heldout -o sets/realarm-heldout

The arm (URDF in ARM_URDF, also written to <out>/arm.urdf) on a static pedestal (part of the
scene: the background shows it, robot masks do not), a base yaw
joint q1 (-165..165 deg), a shoulder pitch q2 (-35..120 deg from horizontal) and an elbow
pitch q3 (-150..150 deg), links with volume (boxes). A floor plane the arm cannot pass
through: poses in collision with the floor or with itself (non-adjacent links) are never
sampled. Directional light with shadows, two or more 64x64 cameras, mild Gaussian sensor
noise (seeded per image). Splits (seeds, cameras, light, scenes) are in
scripts/realistic_arm/splits.json; `heldout` is held out: never tune on it.

Output, the project's image-set format (docs/imageset-format.md):

    images/<view>/NNNNN.png     the arm on the floor (no obstacle)
    masks/<view>/NNNNN.png      exact masks of the moving links (pybullet segmentation), 255
    background/<view>.png       the empty scene (floor and pedestal, no arm)
    obstacle_scene/<view>.png   the first scene, arm absent
    scenes/<scene>/obstacle_scene/<view>.png   every scene, arm absent
    poses.csv                   image,q1_deg,q2_deg,q3_deg (4 decimals; rendered as written)
    joints.ron                  limits, wraps: false
    arm.urdf, world.json        the robot and the split's configuration
    truth/scenes/<scene>/collisions.csv   image,geometric (1 = the arm touches an obstacle:
                                pybullet closest points at distance <= 0)
    truth/scenes/<scene>/obstacle_mask/<view>.png   exact obstacle masks (segmentation: the
                                obstacles' own pixels, shadows excluded), 255 = obstacle

Deterministic: the same split and count give the same files. Written into <out>.partial-<pid>
and renamed when complete. Other scripts import this module for the exact geometry
(`World`, `World.collides`).
"""

import argparse
import json
import math
import os
import shutil
import struct
import sys
import tempfile
import zlib

import numpy as np
import pybullet as p

HERE = os.path.dirname(os.path.abspath(__file__))
SPLITS = os.path.join(HERE, "realistic_arm", "splits.json")
SIZE = 64

# name, min, max (degrees)
JOINTS = [("q1_deg", -165.0, 165.0), ("q2_deg", -35.0, 120.0), ("q3_deg", -150.0, 150.0)]

ARM_URDF = """<?xml version="1.0"?>
<robot name="industrial3">
  <material name="pedestal"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="orange"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="blue"><color rgba="0.15 0.35 0.8 1"/></material>
  <link name="mount">
    <inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="turret">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 0.06"/><geometry><box size="0.2 0.18 0.12"/></geometry><material name="orange"/></visual>
    <collision><origin xyz="0 0 0.06"/><geometry><box size="0.2 0.18 0.12"/></geometry></collision>
  </link>
  <link name="upper_arm">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.25 0 0"/><geometry><box size="0.56 0.09 0.09"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.25 0 0"/><geometry><box size="0.56 0.09 0.09"/></geometry></collision>
  </link>
  <link name="forearm">
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0.24 0 0"/><geometry><box size="0.48 0.07 0.07"/></geometry><material name="blue"/></visual>
    <collision><origin xyz="0.24 0 0"/><geometry><box size="0.48 0.07 0.07"/></geometry></collision>
    <visual><origin xyz="0.49 0 0"/><geometry><box size="0.06 0.12 0.04"/></geometry><material name="pedestal"/></visual>
    <collision><origin xyz="0.49 0 0"/><geometry><box size="0.06 0.12 0.04"/></geometry></collision>
  </link>
  <joint name="q1" type="revolute">
    <parent link="mount"/><child link="turret"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.8798" upper="2.8798" effort="100" velocity="2"/>
  </joint>
  <joint name="q2" type="revolute">
    <parent link="turret"/><child link="upper_arm"/><origin xyz="0 0 0.14"/><axis xyz="0 -1 0"/>
    <limit lower="-0.6109" upper="2.0944" effort="100" velocity="2"/>
  </joint>
  <joint name="q3" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/><origin xyz="0.5 0 0"/><axis xyz="0 -1 0"/>
    <limit lower="-2.618" upper="2.618" effort="100" velocity="2"/>
  </joint>
</robot>
"""

# Pairs of links that must not touch; adjacent links share a joint. The pedestal is a separate
# static body (part of the scene: it never moves, so the background shows it).
SELF_PAIRS = [(0, 2)]
PEDESTAL = {"radius": 0.11, "height": 0.25, "color": [0.25, 0.25, 0.28, 1]}


def load_split(name):
    with open(SPLITS) as f:
        splits = json.load(f)
    if name not in splits or name.startswith("_"):
        sys.exit(f"{SPLITS}: no split named {name!r} (have: {', '.join(k for k in splits if not k.startswith('_'))})")
    return splits[name]


class World:
    """One pybullet client (DIRECT) holding the floor, the arm and optionally a scene."""

    def __init__(self, split):
        self.split = split
        self.cid = p.connect(p.DIRECT)
        self._tmp = tempfile.mkdtemp(prefix="realarm-")
        urdf = os.path.join(self._tmp, "arm.urdf")
        with open(urdf, "w") as f:
            f.write(ARM_URDF)
        c = self.cid
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        floor_vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[3, 3, 0.005],
                                        visualFramePosition=[0, 0, -0.005],
                                        rgbaColor=[0.62, 0.6, 0.55, 1], physicsClientId=c)
        self.floor = p.createMultiBody(0, plane, floor_vis, [0, 0, 0], physicsClientId=c)
        ped = PEDESTAL
        pcol = p.createCollisionShape(p.GEOM_CYLINDER, radius=ped["radius"], height=ped["height"], physicsClientId=c)
        pvis = p.createVisualShape(p.GEOM_CYLINDER, radius=ped["radius"], length=ped["height"],
                                   rgbaColor=ped["color"], physicsClientId=c)
        self.pedestal = p.createMultiBody(0, pcol, pvis, [0, 0, ped["height"] / 2], physicsClientId=c)
        # The arm's mount sits on the pedestal's top (the URDF's joints start at z = 0).
        self.arm = p.loadURDF(urdf, [0, 0, ped["height"]], useFixedBase=True, physicsClientId=c)
        self.obstacles = []
        self.arm_visible = True
        self.views = sorted(split["cameras"])
        self.cams = {}
        for v in self.views:
            cam = split["cameras"][v]
            view = p.computeViewMatrix(cam["eye"], cam["target"], [0, 0, 1], physicsClientId=c)
            proj = p.computeProjectionMatrixFOV(cam["fov_deg"], 1.0, 0.05, 10.0, physicsClientId=c)
            self.cams[v] = (view, proj)

    def close(self):
        p.disconnect(self.cid)
        shutil.rmtree(self._tmp, ignore_errors=True)

    def set_pose(self, q_deg):
        for j, q in enumerate(q_deg):
            p.resetJointState(self.arm, j, math.radians(q), physicsClientId=self.cid)

    def set_scene(self, boxes):
        for b in self.obstacles:
            p.removeBody(b, physicsClientId=self.cid)
        self.obstacles = []
        for box in boxes or []:
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=box["half"], physicsClientId=self.cid)
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=box["half"],
                                      rgbaColor=list(box["color"]) + [1], physicsClientId=self.cid)
            self.obstacles.append(p.createMultiBody(0, col, vis, box["center"], physicsClientId=self.cid))

    def show_arm(self, visible):
        """Hides the arm by moving it far away (TinyRenderer has no per-body visibility)."""
        if visible != self.arm_visible:
            pos = [0, 0, PEDESTAL["height"]] if visible else [0, 0, -50]
            p.resetBasePositionAndOrientation(self.arm, pos, [0, 0, 0, 1], physicsClientId=self.cid)
            self.arm_visible = visible

    def _touch(self, a, b, link_a=None, link_b=None):
        kw = {}
        if link_a is not None:
            kw["linkIndexA"] = link_a
        if link_b is not None:
            kw["linkIndexB"] = link_b
        return len(p.getClosestPoints(a, b, 0.0, physicsClientId=self.cid, **kw)) > 0

    def self_or_floor(self, q_deg):
        """Whether pose `q_deg` touches the floor (a moving link) or itself."""
        self.set_pose(q_deg)
        for link in range(3):
            if self._touch(self.arm, self.floor, link):
                return True
        for link in (1, 2):
            if self._touch(self.arm, self.pedestal, link):
                return True
        return any(self._touch(self.arm, self.arm, a, b) for a, b in SELF_PAIRS)

    def hits_obstacle(self, q_deg):
        """Whether pose `q_deg` touches an obstacle of the current scene (distance <= 0)."""
        self.set_pose(q_deg)
        return any(self._touch(self.arm, o) for o in self.obstacles)

    def collides(self, q_deg):
        """The exact checker: floor, self and the current scene's obstacles."""
        return self.self_or_floor(q_deg) or self.hits_obstacle(q_deg)

    def render(self, view):
        """(rgb HxWx3 uint8, segmentation HxW int) of `view`."""
        vm, pm = self.cams[view]
        light = self.split["light_direction"]
        _, _, rgba, _, seg = p.getCameraImage(
            SIZE, SIZE, vm, pm, lightDirection=light, lightColor=[1, 1, 1], lightDistance=10.0,
            shadow=1, lightAmbientCoeff=0.45, lightDiffuseCoeff=0.6, lightSpecularCoeff=0.05,
            renderer=p.ER_TINY_RENDERER, physicsClientId=self.cid)
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(SIZE, SIZE, 4)[:, :, :3]
        seg = np.asarray(seg).reshape(SIZE, SIZE)
        return rgb, seg


def sample_poses(world, n, seed):
    """n poses uniform within the limits, rounded to 4 decimals, free of floor and self."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = [round(float(rng.uniform(lo, hi)), 4) for _, lo, hi in JOINTS]
        if not world.self_or_floor(q):
            out.append(q)
    return out


def noisy(rgb, sigma, seed):
    if sigma <= 0:
        return rgb
    rng = np.random.default_rng(seed)
    n = rng.normal(0.0, sigma, rgb.shape)
    return np.clip(np.rint(rgb.astype(np.float64) + n), 0, 255).astype(np.uint8)


def write_png(path, img):
    """8-bit RGB (HxWx3) or gray (HxW) PNG, fixed settings (deterministic bytes)."""
    img = np.ascontiguousarray(img)
    h, w = img.shape[:2]
    color = 2 if img.ndim == 3 else 0
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))

    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, color, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(png)


def generate(split_name, out, n=None, overwrite=False):
    split = load_split(split_name)
    n = n or split["poses"]
    if os.path.exists(out) and not overwrite:
        sys.exit(f"{out} exists; pass --overwrite to replace it")
    tmp = f"{out}.partial-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    world = World(split)
    seed, sigma = split["seed"], split["noise_sigma"]
    views = world.views
    poses = sample_poses(world, n, seed)
    names = [f"{i:05d}.png" for i in range(n)]
    # Empty scene and obstacle scenes, arm absent.
    world.show_arm(False)
    for vi, v in enumerate(views):
        rgb, _ = world.render(v)
        write_png(os.path.join(tmp, "background", f"{v}.png"), noisy(rgb, sigma, [seed, 1, vi]))
    scene_names = list(split["scenes"])
    for si, s in enumerate(scene_names):
        world.set_scene(split["scenes"][s])
        for vi, v in enumerate(views):
            rgb, seg = world.render(v)
            img = noisy(rgb, sigma, [seed, 2, si, vi])
            obstacle = np.isin(seg & ((1 << 24) - 1), world.obstacles) & (seg >= 0)
            write_png(os.path.join(tmp, "truth", "scenes", s, "obstacle_mask", f"{v}.png"),
                      obstacle.astype(np.uint8) * 255)
            write_png(os.path.join(tmp, "scenes", s, "obstacle_scene", f"{v}.png"), img)
            if si == 0:
                write_png(os.path.join(tmp, "obstacle_scene", f"{v}.png"), img)
    world.set_scene(None)
    world.show_arm(True)
    for i, (name, q) in enumerate(zip(names, poses)):
        world.set_pose(q)
        for vi, v in enumerate(views):
            rgb, seg = world.render(v)
            write_png(os.path.join(tmp, "images", v, name), noisy(rgb, sigma, [seed, 3, i, vi]))
            mask = ((seg >= 0) & ((seg & ((1 << 24) - 1)) == world.arm)).astype(np.uint8) * 255
            write_png(os.path.join(tmp, "masks", v, name), mask)
        if (i + 1) % 500 == 0:
            print(f"rendered {i + 1}/{n}", file=sys.stderr, flush=True)
    with open(os.path.join(tmp, "poses.csv"), "w") as f:
        f.write("image," + ",".join(j[0] for j in JOINTS) + "\n")
        for name, q in zip(names, poses):
            f.write(name + "," + ",".join(f"{v:.4f}" for v in q) + "\n")
    with open(os.path.join(tmp, "joints.ron"), "w") as f:
        f.write("// joint limits of the rendered industrial arm (scripts/realistic_arm.py)\n{\n")
        for name, lo, hi in JOINTS:
            f.write(f'  "{name}": (min: {lo:g}, max: {hi:g}, wraps: false),\n')
        f.write("}\n")
    with open(os.path.join(tmp, "arm.urdf"), "w") as f:
        f.write(ARM_URDF)
    with open(os.path.join(tmp, "world.json"), "w") as f:
        json.dump({"split": split_name, "count": n, "size": SIZE, "joints": JOINTS, **split}, f, indent=1)
    # Ground truth per scene.
    for s in scene_names:
        world.set_scene(split["scenes"][s])
        d = os.path.join(tmp, "truth", "scenes", s)
        os.makedirs(d, exist_ok=True)
        with open(os.path.join(d, "collisions.csv"), "w") as f:
            f.write("image,geometric\n")
            for name, q in zip(names, poses):
                f.write(f"{name},{int(world.hits_obstacle(q))}\n")
    world.close()
    if os.path.exists(out):
        shutil.rmtree(out)
    os.rename(tmp, out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="dev", help="dev (tune on it) or heldout (never tune on it)")
    ap.add_argument("-o", "--out", required=True)
    ap.add_argument("-n", "--count", type=int, default=None, help="poses (default: the split's)")
    ap.add_argument("--overwrite", action="store_true")
    a = ap.parse_args()
    generate(a.split, a.out, a.count, a.overwrite)


if __name__ == "__main__":
    main()
