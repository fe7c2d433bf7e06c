"""Writes every URDF of the workbench from primitive shapes and the scene catalogue.

Run `python -m workbench.urdf.build` after editing `scenes/catalogue.toml`; a test checks the shipped files
match what this writes, so the catalogue stays the one place where object sizes live.
"""
from __future__ import annotations

import math
from pathlib import Path

from workbench.scenes.catalogue import Catalogue, load_catalogue
from workbench.urdf import ARM, SUGAR, cup_urdf, distractor_urdf, saucer_urdf, spoon_urdf, urdf_dir


def _f(v: float) -> str:
    return f"{v:.6g}"


def _v(vs) -> str:
    return " ".join(_f(v) for v in vs)


def _box_inertia(m: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def _cyl_inertia(m: float, r: float, h: float) -> tuple[float, float, float]:
    i = m * (3 * r * r + h * h) / 12
    return (i, i, m * r * r / 2)


def _inertial(m: float, ixyz: tuple[float, float, float], xyz=(0, 0, 0)) -> str:
    ix, iy, iz = ixyz
    return (f'    <inertial><origin xyz="{_v(xyz)}" rpy="0 0 0"/><mass value="{_f(m)}"/>'
            f'<inertia ixx="{_f(ix)}" ixy="0" ixz="0" iyy="{_f(iy)}" iyz="0" izz="{_f(iz)}"/></inertial>\n')


def _shape(kind: str, geom: str, xyz, rpy, material: str | None = None, collide: bool = True) -> str:
    mat = f'<material name="{material}"/>' if material else ""
    out = f'    <visual><origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/><geometry>{geom}</geometry>{mat}</visual>\n'
    if collide:
        out += f'    <collision><origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/><geometry>{geom}</geometry></collision>\n'
    return out


def _box(size) -> str:
    return f'<box size="{_v(size)}"/>'


def _cyl(r: float, h: float) -> str:
    return f'<cylinder radius="{_f(r)}" length="{_f(h)}"/>'


def _material(name: str, rgba) -> str:
    return f'  <material name="{name}"><color rgba="{_v(rgba)}"/></material>\n'


def _link(name: str, body: str) -> str:
    return f'  <link name="{name}">\n{body}  </link>\n'


def _joint(name: str, kind: str, parent: str, child: str, xyz, axis=None, limit=None) -> str:
    out = f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/><child link="{child}"/>\n'
    out += f'    <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n'
    if axis is not None:
        out += f'    <axis xyz="{_v(axis)}"/>\n'
    if limit is not None:
        lo, hi = limit
        out += f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="2.9" velocity="4.7"/>\n'
        out += '    <dynamics damping="0.05" friction="0.0"/>\n'
    return out + "  </joint>\n"


def _robot(name: str, body: str) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}</robot>\n'


def arm_urdf() -> str:
    """The SO-101-like arm of the design (README: The arm): fixed joint names, origins, axes and limits; a `tcp` link."""
    body = _material("servo", (0.12, 0.12, 0.14, 1)) + _material("shell", (0.95, 0.55, 0.10, 1))
    m = 0.09

    def box_link(name: str, size, xyz, rpy=(0, 0, 0), mat="shell", mass=m) -> str:
        return _link(name, _inertial(mass, _box_inertia(mass, *size), xyz) + _shape("box", _box(size), xyz, rpy, mat))

    body += _link("base", _inertial(0.4, _cyl_inertia(0.4, 0.045, 0.0624), (0, 0, 0.0312))
                  + _shape("cyl", _cyl(0.045, 0.0624), (0, 0, 0.0312), (0, 0, 0), "servo"))
    body += box_link("shoulder", (0.06, 0.05, 0.05), (0.015, 0, 0.027), mat="servo")
    tilt = math.atan2(0.028, 0.1126)
    body += box_link("upper_arm", (0.03, 0.035, 0.125), (0.014, 0, 0.0563), (0, tilt, 0))
    body += box_link("lower_arm", (0.14, 0.03, 0.03), (0.0675, 0, 0.0026))
    body += box_link("wrist", (0.061, 0.03, 0.03), (0.03, 0, 0), mat="servo")
    gripper = (_inertial(m, _box_inertia(m, 0.06, 0.05, 0.035), (0.03, 0, 0))
               + _shape("box", _box((0.024, 0.05, 0.035)), (0.012, 0, 0), (0, 0, 0), "servo")
               + _shape("box", _box((0.079, 0.008, 0.02)), (0.0635, -0.0105, 0), (0, 0, 0), "shell"))
    body += _link("gripper", gripper)
    body += box_link("jaw", (0.079, 0.008, 0.02), (0.0395, -0.0055, 0), mass=0.08)
    body += _link("tcp", _inertial(0.001, (1e-8, 1e-8, 1e-8)))
    body += _joint("shoulder_pan", "revolute", "base", "shoulder", (0, 0, 0.0624), (0, 0, 1), (-1.92, 1.92))
    body += _joint("shoulder_lift", "revolute", "shoulder", "upper_arm", (0.0304, 0, 0.0542), (0, 1, 0), (-1.745, 1.745))
    body += _joint("elbow_flex", "revolute", "upper_arm", "lower_arm", (0.028, 0, 0.1126), (0, 1, 0), (-1.69, 1.69))
    body += _joint("wrist_flex", "revolute", "lower_arm", "wrist", (0.1349, 0, 0.0052), (0, 1, 0), (-1.658, 1.658))
    body += _joint("wrist_roll", "revolute", "wrist", "gripper", (0.0611, 0, 0), (1, 0, 0), (-2.79, 2.79))
    body += _joint("gripper", "revolute", "gripper", "jaw", (0.024, 0.016, 0), (0, 0, 1), (-0.175, 1.745))
    body += _joint("tcp_joint", "fixed", "gripper", "tcp", (0.098, 0, 0))
    return _robot("so101_arm", body)


def cup_urdf_text(cat: Catalogue, cup: str, content: str | None) -> str:
    """A hollow cup: a bottom disc and a ring of wall boxes, origin at the bottom centre."""
    spec = cat.cup(cup)
    g = cat.cup_geometry
    r, h, t = spec.rim_diameter / 2, spec.height, g.wall
    n = g.segments
    chord = 2 * r * math.sin(math.pi / n) * 1.08
    shapes = _shape("cyl", _cyl(r, g.bottom), (0, 0, g.bottom / 2), (0, 0, 0), "cup")
    for k in range(n):
        a = 2 * math.pi * k / n
        c = r - t / 2
        shapes += _shape("box", _box((t, chord, h)), (c * math.cos(a), c * math.sin(a), h / 2), (0, 0, a), "cup")
    mats = _material("cup", spec.rgba)
    if content is not None:
        fill = cat.contents[content]
        z = max(g.bottom + 0.004, fill.level * h)
        mats += _material(content, fill.rgba)
        shapes += _shape("cyl", _cyl(r - t - 0.0005, 0.006), (0, 0, z - 0.003), (0, 0, 0), content, collide=False)
    inertial = _inertial(g.mass, _cyl_inertia(g.mass, r, h), (0, 0, h / 3))
    name = f"cup_{cup}" + (f"_{content}" if content else "")
    return _robot(name, mats + _link("cup", inertial + shapes))


def spoon_urdf_text(cat: Catalogue, spoon: str) -> str:
    """A spoon lying flat: origin at the grasp point on the handle's centre line."""
    spec = cat.spoon(spoon)
    g = cat.spoon_geometry
    length, width, height = g.handle
    hz = 0.0
    shapes = _shape("box", _box((length, width, height)), (-0.0025, 0, hz), (0, 0, 0), "spoon")
    bowl_z = -height / 2 + g.bowl_thickness / 2
    shapes += _shape("cyl", _cyl(g.bowl_radius, g.bowl_thickness), (g.bowl_offset, 0, bowl_z), (0, 0, 0), "spoon")
    inertial = _inertial(g.mass, _box_inertia(g.mass, length + 2 * g.bowl_radius, 2 * g.bowl_radius, height),
                         (0.01, 0, 0))
    return _robot(f"spoon_{spoon}", _material("spoon", spec.rgba) + _link("spoon", inertial + shapes))


def sugar_urdf_text(cat: Catalogue) -> str:
    """add_sugar's cube, origin at its centre."""
    g = cat.sugar
    shapes = _shape("cube", _box((g.size, g.size, g.size)), (0, 0, 0), (0, 0, 0), "sugar")
    inertial = _inertial(g.mass, _box_inertia(g.mass, g.size, g.size, g.size))
    # spinning and rolling friction: without them a cube that lands on a corner spins on the cup's floor for ever
    contact = ('    <contact><lateral_friction value="1.0"/><spinning_friction value="0.002"/>'
               '<rolling_friction value="0.0002"/></contact>\n')
    return _robot("sugar", _material("sugar", g.rgba) + _link("sugar", inertial + shapes + contact))


def saucer_urdf_text(cat: Catalogue, saucer: str) -> str:
    """A flat disc, origin at its bottom centre."""
    spec = cat.saucer(saucer)
    r, t, m = spec.diameter / 2, spec.thickness, 0.15
    shapes = _shape("disc", _cyl(r, t), (0, 0, t / 2), (0, 0, 0), "saucer")
    inertial = _inertial(m, _cyl_inertia(m, r, t), (0, 0, t / 2))
    return _robot(f"saucer_{saucer}", _material("saucer", spec.rgba) + _link("saucer", inertial + shapes))


def distractor_urdf_text(cat: Catalogue, kind: str) -> str:
    """Phone, key or pen: a box (the pen a lying cylinder), origin at the centre of its footprint."""
    spec = cat.distractors[kind]
    x, y, z = spec.size
    m = 0.05
    if kind == "pen":
        geom, rpy = _cyl(y / 2, x), (0, math.pi / 2, 0)
    else:
        geom, rpy = _box((x, y, z)), (0, 0, 0)
    shapes = _shape("shape", geom, (0, 0, z / 2), rpy, kind)
    if kind == "key":
        shapes += _shape("ring", _cyl(0.013, z), (-x / 2 - 0.01, 0, z / 2), (0, 0, 0), kind)
    inertial = _inertial(m, _box_inertia(m, x, y, z), (0, 0, z / 2))
    return _robot(f"distractor_{kind}", _material(kind, spec.rgba) + _link(kind, inertial + shapes))


def table_urdf_text(cat: Catalogue) -> str:
    x, y, z = cat.table.size
    cx, cy = cat.table.centre_xy
    body = _material("wood", cat.table.rgba)
    body += _link("table", _inertial(10.0, _box_inertia(10.0, x, y, z), (cx, cy, -z / 2))
                  + _shape("top", _box((x, y, z)), (cx, cy, -z / 2), (0, 0, 0), "wood"))
    return _robot("table", body)


def all_urdfs(cat: Catalogue) -> dict[str, str]:
    """File name -> URDF text for everything the workbench loads."""
    files = {ARM: arm_urdf(), "table.urdf": table_urdf_text(cat)}
    for cup in cat.cups:
        for content in (None, *cat.contents):
            files[cup_urdf(cup.name, content)] = cup_urdf_text(cat, cup.name, content)
    for spoon in cat.spoons:
        files[spoon_urdf(spoon.name)] = spoon_urdf_text(cat, spoon.name)
    for kind in cat.distractors:
        files[distractor_urdf(kind)] = distractor_urdf_text(cat, kind)
    files[SUGAR] = sugar_urdf_text(cat)
    for saucer in cat.saucers:
        files[saucer_urdf(saucer.name)] = saucer_urdf_text(cat, saucer.name)
    return files


def main(out: Path | None = None) -> None:
    out = out or urdf_dir()
    for name, text in all_urdfs(load_catalogue()).items():
        (out / name).write_text(text)
    print(f"wrote URDFs to {out}")


if __name__ == "__main__":
    main()
