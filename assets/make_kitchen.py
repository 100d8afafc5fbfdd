"""Write assets/kitchen.xml: the toy kitchen built from primitives (rings of boxes for walls).

Run `python assets/make_kitchen.py` after changing a dimension; the output is committed.
"""

from __future__ import annotations

import math
from pathlib import Path

from kitchen_sim.dimensions import BALL, COUNTER, LID, PAN, PAN_DENSITY, PLATE, POT, RING_SEGMENTS, SINK

OBJECT_CLASS = 'contype="1" conaffinity="3" condim="4" friction="1 0.01 0.0001"'


def ring(prefix: str, radius: float, wall: float, z0: float, z1: float, rgba: str,
         density: float = 1000.0) -> list[str]:
    """Boxes approximating a cylindrical wall between heights z0 and z1."""
    mid = radius - wall / 2
    half_len = mid * math.tan(math.pi / RING_SEGMENTS) + wall / 2
    lines = []
    for i in range(RING_SEGMENTS):
        a = 2 * math.pi * i / RING_SEGMENTS
        lines.append(
            f'<geom name="{prefix}_wall{i:02d}" type="box" pos="{mid * math.cos(a):.5f} '
            f'{mid * math.sin(a):.5f} {(z0 + z1) / 2:.5f}" euler="0 0 {a:.5f}" '
            f'size="{wall / 2:.5f} {half_len:.5f} {(z1 - z0) / 2:.5f}" rgba="{rgba}" density="{density:g}"/>'
        )
    return lines


def counter() -> list[str]:
    (x0, x1), (y0, y1), t = COUNTER["x"], COUNTER["y"], COUNTER["thickness"]
    (sx0, sx1), (sy0, sy1) = SINK["x"], SINK["y"]
    pieces = {  # four slabs around the sink hole
        "back": (x0, sx0, y0, y1), "front": (sx1, x1, y0, y1),
        "left": (sx0, sx1, sy1, y1), "right": (sx0, sx1, y0, sy0),
    }
    out = []
    for name, (a0, a1, b0, b1) in pieces.items():
        out.append(
            f'<geom name="counter_{name}" type="box" pos="{(a0 + a1) / 2:.4f} {(b0 + b1) / 2:.4f} '
            f'{-t / 2:.4f}" size="{(a1 - a0) / 2:.4f} {(b1 - b0) / 2:.4f} {t / 2:.4f}" '
            f'material="counter"/>'
        )
    d, w = SINK["depth"], SINK["wall"]
    cx, cy = (sx0 + sx1) / 2, (sy0 + sy1) / 2
    hx, hy = (sx1 - sx0) / 2, (sy1 - sy0) / 2
    out.append(f'<geom name="sink_floor" type="box" pos="{cx:.4f} {cy:.4f} {-d - w / 2:.4f}" '
               f'size="{hx + w:.4f} {hy + w:.4f} {w / 2:.4f}" material="sink"/>')
    walls = {"back": (cx - hx - w / 2, cy, w / 2, hy + w), "front": (cx + hx + w / 2, cy, w / 2, hy + w),
             "left": (cx, cy + hy + w / 2, hx, w / 2), "right": (cx, cy - hy - w / 2, hx, w / 2)}
    for name, (px, py, sx, sy) in walls.items():
        out.append(f'<geom name="sink_wall_{name}" type="box" pos="{px:.4f} {py:.4f} {-d / 2:.4f}" '
                   f'size="{sx:.4f} {sy:.4f} {d / 2:.4f}" material="sink"/>')
    return out


def lid(name: str, pos: tuple[float, float, float], rgba: str) -> list[str]:
    r, h, kr, kh = LID["radius"], LID["half_thick"], LID["knob_radius"], LID["knob_half"]
    return [
        f'<body name="{name}" pos="{pos[0]} {pos[1]} {pos[2]:.4f}">',
        f'  <freejoint name="{name}_free"/>',
        f'  <geom name="{name}_disc" type="cylinder" size="{r} {h}" mass="{LID["mass"] * 0.8:.4f}" rgba="{rgba}"/>',
        f'  <geom name="{name}_knob" type="cylinder" pos="0 0 {h + kh:.4f}" size="{kr} {kh}" '
        f'mass="{LID["mass"] * 0.2:.4f}" rgba="0.15 0.15 0.15 1" friction="1.2 0.02 0.0001"/>',
        f'  <site name="{name}_knob_top" pos="0 0 {h + 2 * kh:.4f}" size="0.003" group="4"/>',
        "</body>",
    ]


def objects() -> list[str]:
    out = []
    # Pot: floor + ring wall, lid A resting on the rim.
    px, py = POT["pos"]
    out += [f'<body name="pot" pos="{px} {py} 0">', '  <freejoint name="pot_free"/>',
            f'  <geom name="pot_floor" type="cylinder" pos="0 0 0.003" size="{POT["radius"]} 0.003" '
            f'mass="{POT["mass"] * 0.4}" rgba="0.55 0.57 0.62 1"/>']
    out += ["  " + g for g in ring("pot", POT["radius"], POT["wall"], 0.006, POT["height"], "0.55 0.57 0.62 1")]
    out += ["</body>"]
    out += lid("lid_a", (px, py, POT["height"] + LID["half_thick"]), "0.80 0.30 0.25 1")
    # Frying pan: thin base, low wall, a handle pointing toward the robot (local -x).
    fx, fy = PAN["pos"]
    yaw = math.atan2(fy, fx)
    hx, hy, hz = PAN["handle"]
    out += [f'<body name="pan" pos="{fx} {fy} 0" euler="0 0 {yaw:.5f}">', '  <freejoint name="pan_free"/>',
            f'  <geom name="pan_base" type="cylinder" pos="0 0 {PAN["base"] / 2}" '
            f'size="{PAN["radius"]} {PAN["base"] / 2}" density="{PAN_DENSITY}" rgba="0.12 0.12 0.14 1"/>']
    out += ["  " + g for g in ring("pan", PAN["radius"], PAN["wall"], PAN["base"], PAN["height"], "0.12 0.12 0.14 1",
                                   PAN_DENSITY)]
    out += [f'  <geom name="pan_handle" type="box" pos="{-(PAN["radius"] + hx):.4f} 0 {PAN["handle_z"]}" '
            f'size="{hx} {hy} {hz}" density="{PAN_DENSITY}" rgba="0.45 0.28 0.12 1" friction="1.2 0.02 0.0001"/>',
            f'  <site name="pan_handle_grip" pos="{-(PAN["radius"] + hx * 0.8):.4f} 0 {PAN["handle_z"]}" '
            'size="0.003" group="4"/>',
            "</body>"]
    # Plate with lid B on it.
    qx, qy = PLATE["pos"]
    out += [f'<body name="plate" pos="{qx} {qy} {PLATE["half_thick"]}">', '  <freejoint name="plate_free"/>',
            f'  <geom name="plate_disc" type="cylinder" size="{PLATE["radius"]} {PLATE["half_thick"]}" '
            f'mass="{PLATE["mass"]}" rgba="0.92 0.92 0.88 1"/>', "</body>"]
    out += lid("lid_b", (qx, qy, 2 * PLATE["half_thick"] + LID["half_thick"]), "0.25 0.45 0.80 1")
    bx, by = BALL["pos"]
    out += [f'<body name="ball" pos="{bx} {by} {BALL["radius"]}">', '  <freejoint name="ball_free"/>',
            f'  <geom name="ball_geom" type="sphere" size="{BALL["radius"]}" mass="{BALL["mass"]}" '
            f'condim="6" friction="1 0.01 0.002" rgba="0.95 0.75 0.10 1"/>', "</body>"]
    return out


def kitchen_xml() -> str:
    head = [
        "<!-- The toy kitchen. GENERATED by assets/make_kitchen.py: edit that file, not this one. -->",
        '<mujoco model="kitchen">',
        "  <asset>",
        '    <material name="counter" rgba="0.76 0.70 0.60 1"/>',
        '    <material name="sink" rgba="0.70 0.74 0.78 1"/>',
        "  </asset>",
        "  <default>",
        f'    <default class="kitchen"><geom {OBJECT_CLASS}/></default>',
        "  </default>",
        '  <worldbody>',
        '    <body name="kitchen" childclass="kitchen">',
    ]
    body = ["      " + line for line in counter()]
    body += ['    </body>']
    body += ["    " + line.replace("<body ", '<body childclass="kitchen" ', 1) if line.startswith("<body ") else "    " + line
             for line in objects()]
    body += [
        '    <body name="occluder" mocap="true" pos="0.3 0 -2">',
        '      <geom name="occluder_panel" type="box" size="0.05 0.05 0.004" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1"/>',
        "    </body>",
    ]
    return "\n".join(head + body + ["  </worldbody>", "</mujoco>", ""])


if __name__ == "__main__":
    out = Path(__file__).with_name("kitchen.xml")
    out.write_text(kitchen_xml())
    print(f"wrote {out}")
