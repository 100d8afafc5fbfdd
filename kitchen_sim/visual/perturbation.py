"""What one randomised rendering changes: camera poses, light, colours, visual-only distractors, props' places.

A `VisualPerturbation` is a concrete draw (`kitchen_sim.visual.ranges` draws them); applying it
changes only what the cameras see (`kitchen_sim.visual.views`), never the physics. It turns into
plain JSON and back, so it can be recorded in an episode file and rebuilt from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

# The surfaces whose colour `colours` changes, each one group of geoms (or a material) that shares
# a colour, in a fixed order (the order colour shifts are drawn in). The robot keeps its colours.
COLOUR_GROUPS = {
    "counter": "material:counter", "sink": "material:sink",
    "pot": ("pot_floor", "pot_wall"), "lid_a": ("lid_a_disc",), "lid_a_knob": ("lid_a_knob",),
    "pan": ("pan_base", "pan_wall"), "pan_handle": ("pan_handle",), "plate": ("plate_disc",),
    "lid_b": ("lid_b_disc",), "lid_b_knob": ("lid_b_knob",), "ball": ("ball_geom",),
}
DISTRACTOR_SHAPES = ("box", "cylinder", "sphere")

Vec = tuple[float, float, float]


def _vec(values) -> Vec:
    x, y, z = (float(v) for v in values)
    return (x, y, z)


@dataclass(frozen=True)
class CameraOffset:
    """A camera mounted off its nominal pose."""

    rotation: Vec = (0.0, 0.0, 0.0)  # rotation vector (rad), in the camera's own frame
    shift: Vec = (0.0, 0.0, 0.0)  # metres, in the frame of the body the camera is fixed to


@dataclass(frozen=True)
class LightChange:
    """Every light of the scene scaled and tinted, the ceiling light turned."""

    scale: float = 1.0  # intensity factor: headlight ambient and diffuse, ceiling light diffuse
    tilt: Vec = (0.0, 0.0, 0.0)  # rotation vector (rad) applied to the ceiling light's direction
    tint: Vec = (1.0, 1.0, 1.0)  # factor per colour channel (R, G, B) of every light


@dataclass(frozen=True)
class Distractor:
    """A visual-only object standing on the counter (it collides with nothing)."""

    shape: str  # one of DISTRACTOR_SHAPES
    pos: tuple[float, float]  # (x, y) on the counter, metres
    size: Vec  # MuJoCo geom size: box half extents; cylinder (radius, half height, -); sphere (radius, -, -)
    yaw: float  # rad
    rgb: Vec

    def __post_init__(self):
        if self.shape not in DISTRACTOR_SHAPES:
            raise ValueError(f"unknown distractor shape {self.shape!r}; valid: {', '.join(DISTRACTOR_SHAPES)}")

    @property
    def height(self) -> float:
        """Half of the object's height: how far its centre stands above the counter."""
        return self.size[0] if self.shape == "sphere" else self.size[1 if self.shape == "cylinder" else 2]


@dataclass(frozen=True)
class VisualPerturbation:
    """One drawn visual condition; the default changes nothing."""

    cameras: dict[str, CameraOffset] = field(default_factory=dict)  # only the cameras it moves
    light: LightChange = LightChange()
    colours: dict[str, Vec] = field(default_factory=dict)  # COLOUR_GROUPS name -> RGB shift
    distractors: tuple[Distractor, ...] = ()
    props: dict[str, tuple[float, float]] = field(default_factory=dict)  # free body -> (dx, dy) m, drawn only

    @property
    def nominal(self) -> bool:
        """Whether it changes nothing at all."""
        return self == VisualPerturbation()

    def to_json(self) -> dict:
        """Plain JSON (lists and numbers), as recorded in episode files ("props" only when some move,
        so that every record written before the factor existed reads the same)."""
        body = {"cameras": {c: {"rotation": list(o.rotation), "shift": list(o.shift)} for c, o in self.cameras.items()},
                "light": {"scale": self.light.scale, "tilt": list(self.light.tilt), "tint": list(self.light.tint)},
                "colours": {g: list(v) for g, v in self.colours.items()},
                "distractors": [{"shape": d.shape, "pos": list(d.pos), "size": list(d.size), "yaw": d.yaw,
                                 "rgb": list(d.rgb)} for d in self.distractors]}
        if self.props:
            body["props"] = {name: list(offset) for name, offset in self.props.items()}
        return body

    @classmethod
    def from_json(cls, body: dict) -> VisualPerturbation:
        """The perturbation `to_json` wrote (missing parts change nothing)."""
        light = body.get("light", {})
        return cls(
            cameras={c: CameraOffset(_vec(o["rotation"]), _vec(o["shift"])) for c, o in body.get("cameras", {}).items()},
            light=LightChange(float(light.get("scale", 1.0)), _vec(light.get("tilt", (0, 0, 0))),
                              _vec(light.get("tint", (1, 1, 1)))),
            colours={g: _vec(v) for g, v in body.get("colours", {}).items()},
            distractors=tuple(Distractor(d["shape"], (float(d["pos"][0]), float(d["pos"][1])), _vec(d["size"]),
                                         float(d["yaw"]), _vec(d["rgb"])) for d in body.get("distractors", [])),
            props={name: (float(o[0]), float(o[1])) for name, o in body.get("props", {}).items()})
