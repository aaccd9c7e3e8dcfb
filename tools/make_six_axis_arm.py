#!/usr/bin/env python3
"""Writes data/robots/six_axis_arm.{urdf,srdf} and six_axis_arm_spheres.txt: a six-axis arm in the layout of the
usual industrial-arm descriptions (a `base_link` root with a `base` frame fixed beside it, a wrist ending in `flange`
and `tool0`, continuous last joint), used by the URDF example and tests as "a user's own robot".

The spheres cover each link's segment from its joint to the next joint (the child joint's origin, in the link frame),
spaced at most one radius apart. The SRDF disables the pairs that touch at every configuration by construction:
links two joints apart where the offsets are shorter than the sum of the radii (and one adjacent pair, as SRDF
files list them).

Run: python3 tools/make_six_axis_arm.py data/robots
"""
import math
import sys
from pathlib import Path

PI = math.pi
# name, parent, child, type, origin xyz, origin rpy, axis, (lower, upper)
JOINTS = [
    ("base_link-base_fixed_joint", "base_link", "base", "fixed", (0, 0, 0), (0, 0, PI), None, None),
    ("shoulder_pan_joint", "base_link", "shoulder_link", "revolute", (0, 0, 0.0892), (0, 0, 0), (0, 0, 1), (-2 * PI, 2 * PI)),
    ("shoulder_lift_joint", "shoulder_link", "upper_arm_link", "revolute", (0, 0, 0), (PI / 2, 0, 0), (0, 0, 1), (-2 * PI, 2 * PI)),
    ("elbow_joint", "upper_arm_link", "forearm_link", "revolute", (-0.425, 0, 0), (0, 0, 0), (0, 0, 1), (-PI, PI)),
    ("wrist_1_joint", "forearm_link", "wrist_1_link", "revolute", (-0.392, 0, 0.1092), (0, 0, 0), (0, 0, 1), (-2 * PI, 2 * PI)),
    ("wrist_2_joint", "wrist_1_link", "wrist_2_link", "revolute", (0, -0.0947, 0), (PI / 2, 0, 0), (0, 0, 1), (-2 * PI, 2 * PI)),
    ("wrist_3_joint", "wrist_2_link", "wrist_3_link", "continuous", (0, 0.0823, 0), (-PI / 2, 0, 0), (0, 0, 1), None),
    ("wrist_3-flange", "wrist_3_link", "flange", "fixed", (0, 0, 0), (0, -PI / 2, -PI / 2), None, None),
    ("flange-tool0", "flange", "tool0", "fixed", (0.15, 0, 0), (PI / 2, 0, PI / 2), None, None),
]
# link -> (radius, extra segment end points beyond the child joint origins)
RADII = {"base_link": 0.075, "shoulder_link": 0.07, "upper_arm_link": 0.06, "forearm_link": 0.05,
         "wrist_1_link": 0.045, "wrist_2_link": 0.045, "wrist_3_link": 0.04, "flange": 0.035}
# The pairs two joints apart whose spheres overlap at every configuration (measured over 2000 random ones).
DISABLED = [("base_link", "upper_arm_link"), ("forearm_link", "wrist_2_link"), ("wrist_1_link", "wrist_3_link")]


def number(x):
    """The shortest text that reads back as the same double (so that pi in the URDF is M_PI)."""
    x = float(x) + 0.0  # + 0.0 turns -0 into 0
    return "0" if x == 0 else repr(x)


def fmt(v):
    return " ".join(number(x) for x in v)


def urdf():
    links = ["base_link"] + [j[2] for j in JOINTS]
    out = ['<?xml version="1.0"?>', "<!-- Written by tools/make_six_axis_arm.py -->", '<robot name="six_axis_arm">']
    for link in links:
        out.append(f'  <link name="{link}"/>')
    for name, parent, child, kind, xyz, rpy, axis, limits in JOINTS:
        out.append(f'  <joint name="{name}" type="{kind}">')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="{child}"/>')
        out.append(f'    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>')
        if axis:
            out.append(f'    <axis xyz="{fmt(axis)}"/>')
        if limits:
            out.append(f'    <limit lower="{number(limits[0])}" upper="{number(limits[1])}" effort="150" velocity="3.15"/>')
        elif kind == "continuous":
            out.append('    <limit effort="28" velocity="3.2"/>')
        out.append("  </joint>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def srdf():
    out = ['<?xml version="1.0"?>', "<!-- Written by tools/make_six_axis_arm.py -->", '<robot name="six_axis_arm">']
    for a, b in DISABLED:
        out.append(f'  <disable_collisions link1="{a}" link2="{b}" reason="Never"/>')
    out.append('  <disable_collisions link1="base" link2="shoulder_link" reason="Adjacent"/>')
    out.append("</robot>")
    return "\n".join(out) + "\n"


def spheres():
    out = ["# link x y z radius (link frame, metres); written by tools/make_six_axis_arm.py"]
    ends = {}  # link -> the origins of its child joints (its segment ends), zero-length ones dropped
    for name, parent, child, kind, xyz, rpy, axis, limits in JOINTS:
        if parent in RADII and (kind != "fixed" or child == "tool0") and any(xyz):
            ends.setdefault(parent, []).append(xyz)
    for link, r in RADII.items():
        for end in ends.get(link, [(0, 0, 0)]):
            length = math.sqrt(sum(x * x for x in end))
            n = max(1, math.ceil(length / r))
            for k in range(n + 1):
                t = k / n
                out.append(f"{link} {fmt([round(t * x, 12) for x in end])} {number(r)}")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "data/robots")
    (folder / "six_axis_arm.urdf").write_text(urdf())
    (folder / "six_axis_arm.srdf").write_text(srdf())
    (folder / "six_axis_arm_spheres.txt").write_text(spheres())
