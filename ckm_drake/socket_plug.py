"""A NEMA 1-15 wall socket and its plug as Drake geometry: what the tip camera sees and what can mate.

NEMA 1-15 (two flat blades, no ground pin) is the likeliest standard of the paper's lab (the authors are in
Taiwan, which uses it). Dimensions from NEMA WD-6 as far as they are known here: blades 6.35 mm (hot) and
7.94 mm (neutral) wide, 1.52 mm thick, 15.9 mm long, 12.7 mm apart centre to centre. The slot clearance is a
setting (``SocketParams.clearance``); the faceplate sizes are those of a common US single-gang plate.

Frames: the receptacle frame R has its origin on the receptacle's face, midway between the two slots, +z
out of the wall (a plug goes in along -z), +x from the hot slot towards the neutral one, +y up. The plug
frame P is at the front face of the plug body, between the blade roots, blades along -z: a plug fully in
has X_RP = identity. Looks (``SocketLook``) vary the faceplate's layout and colours so that a detector does
not learn one picture.
"""

import dataclasses
import math

import numpy as np
from pydrake.geometry import Box, Convex, Cylinder
from pydrake.math import RigidTransform, RotationMatrix

from ckm_drake.declared import param

BLADE_THICKNESS = 1.52e-3
HOT_BLADE_WIDTH = 6.35e-3
NEUTRAL_BLADE_WIDTH = 7.94e-3
BLADE_LENGTH = 15.9e-3
BLADE_SPACING = 12.7e-3
LAYOUTS = ("single", "duplex", "strip")


@dataclasses.dataclass
class SocketParams:
    """The receptacle's and plug's sizes and physics (NEMA 1-15; the clearances are assumed)."""

    clearance: float = param(0.35e-3, unit="m", range=(0.0, 0.002))
    """Slot clearance on each side of a blade [m] (assumed)."""
    slot_depth: float = param(0.025, unit="m", range=(0.018, 0.05))
    """Depth of each slot behind the face [m]."""
    receptacle_width: float = param(0.035, unit="m", range=(0.0, math.inf), open_lo=True)
    receptacle_height: float = param(0.040, unit="m", range=(0.0, math.inf), open_lo=True)
    """The raised receptacle face around the two slots [m] (the 'socket' a detector finds)."""
    plug_body: list[float] = dataclasses.field(default_factory=lambda: [0.032, 0.022, 0.026])
    """Plug body width (x), height (y) and depth (z) [m]."""
    cable_radius: float = param(0.0035, unit="m", range=(0.0, math.inf), open_lo=True)
    cable_length: float = param(0.06, unit="m", range=(0.0, math.inf), open_lo=True)
    plug_mass: float = param(0.035, unit="kg", range=(0.001, 1.0))
    """Plug with its cable stub [kg]."""
    friction: float = param(0.3, unit="", range=(0.0, 2.0))
    """Coulomb friction of blade on slot (plastic and brass)."""
    blade_chamfer: float = param(0.5e-3, unit="m", range=(0.0, 0.0007))
    """The blade tips' long edges (across the thickness) are cut at 45 degrees by this much [m]..."""
    blade_corner: float = param(1.5e-3, unit="m", range=(0.0, 0.003))
    """... and their corners (across the width) by this much [m] (assumed: a real blade's tip is rounded;
    0 and 0 give square tips, which meet the face flat)."""
    contact_depth: float = param(4e-3, unit="m", range=(0.0, 0.012))
    """The receptacle's contacts start this far behind its face [m] (the face's thickness, assumed): the
    blades go in this far unheld, then the retention grips them."""

    def slot_size(self, neutral: bool) -> tuple[float, float]:
        """Slot width (x) and height (y) [m]: the blade plus the clearance on each side."""
        width = NEUTRAL_BLADE_WIDTH if neutral else HOT_BLADE_WIDTH
        return BLADE_THICKNESS + 2 * self.clearance, width + 2 * self.clearance


@dataclasses.dataclass
class SocketLook:
    """How one socket installation looks (a data set draws many)."""

    layout: str = "single"
    """'single' (one receptacle on a wall plate), 'duplex' (two, one above the other) or 'strip' (a power
    strip of four in a row)."""
    plate_rgba: list[float] = dataclasses.field(default_factory=lambda: [0.93, 0.91, 0.85, 1.0])
    receptacle_rgba: list[float] = dataclasses.field(default_factory=lambda: [0.95, 0.93, 0.88, 1.0])
    slot_rgba: list[float] = dataclasses.field(default_factory=lambda: [0.05, 0.05, 0.05, 1.0])
    plug_rgba: list[float] = dataclasses.field(default_factory=lambda: [0.12, 0.12, 0.12, 1.0])

    def receptacle_poses(self) -> list[RigidTransform]:
        """X_IR of each receptacle in the installation frame I (its centre on the wall, +z out)."""
        if self.layout == "single":
            return [RigidTransform([0.0, 0.0, 0.0])]
        if self.layout == "duplex":
            return [RigidTransform([0.0, 0.0195, 0.0]), RigidTransform([0.0, -0.0195, 0.0])]
        if self.layout == "strip":  # receptacles turned a quarter turn, as on many strips
            turn = RotationMatrix.MakeZRotation(np.pi / 2)
            return [RigidTransform(turn, [x, 0.0, 0.0]) for x in (-0.09, -0.03, 0.03, 0.09)]
        raise ValueError(f"layout = {self.layout!r}; allowed: {', '.join(LAYOUTS)}")

    def plate_size(self) -> list[float]:
        return {
            "single": [0.070, 0.115, 0.006],
            "duplex": [0.070, 0.115, 0.006],
            "strip": [0.27, 0.055, 0.04],
        }[self.layout]


@dataclasses.dataclass
class Part:
    """One shape of a model: pose in the model's frame, shape, colour, and whether it collides."""

    name: str
    X: RigidTransform
    shape: object
    rgba: list[float]
    collide: bool = True
    collision_shape: object = None
    """The shape it collides with, where it differs from the one drawn (a blade's chamfered tip)."""


def _box(name, xyz, size, rgba, collide=True) -> Part:
    return Part(name, RigidTransform(xyz), Box(*size), rgba, collide)


def receptacle_parts(params: SocketParams, look: SocketLook, name: str = "receptacle") -> list[Part]:
    """One receptacle in its frame R: a raised face with two real slots (walls on four sides, a floor),
    so that blades can go in only where the slots are."""
    w, h, depth = params.receptacle_width, params.receptacle_height, params.slot_depth
    face = 0.004  # the face's thickness above the plate
    parts = []
    slots = [(-BLADE_SPACING / 2, params.slot_size(False)), (BLADE_SPACING / 2, params.slot_size(True))]
    # The face, cut into strips around the slots: left, between, right, and above/below each slot.
    x_edges = [-w / 2]
    for x, (sw, _) in slots:
        x_edges += [x - sw / 2, x + sw / 2]
    x_edges.append(w / 2)
    for k in range(0, len(x_edges), 2):
        x0, x1 = x_edges[k], x_edges[k + 1]
        parts.append(
            _box(f"{name}_face{k}", [(x0 + x1) / 2, 0, -face / 2], [x1 - x0, h, face], look.receptacle_rgba)
        )
    for i, (x, (sw, sh)) in enumerate(slots):
        for sign in (-1, 1):
            y0 = sign * (sh / 2 + (h / 2 - sh / 2) / 2)
            parts.append(
                _box(
                    f"{name}_face_s{i}{sign}",
                    [x, y0, -face / 2],
                    [sw, h / 2 - sh / 2, face],
                    look.receptacle_rgba,
                )
            )
        wall = 0.002
        for sign in (-1, 1):  # the slot's side walls (across its thickness) and end walls (along its width)
            parts.append(
                _box(
                    f"{name}_slot{i}_side{sign}",
                    [x + sign * (sw + wall) / 2, 0, -face - depth / 2],
                    [wall, sh + 2 * wall, depth],
                    look.slot_rgba,
                )
            )
            parts.append(
                _box(
                    f"{name}_slot{i}_end{sign}",
                    [x, sign * (sh + wall) / 2, -face - depth / 2],
                    [sw, wall, depth],
                    look.slot_rgba,
                )
            )
        parts.append(
            _box(f"{name}_slot{i}_floor", [x, 0, -face - depth - 0.001], [sw, sh, 0.002], look.slot_rgba)
        )
        # What the camera sees in the slot: a dark patch inside the face's thickness, in front of the plate
        # (the slot's walls run on behind it, through the plate, which does not collide).
        dark = _box(f"{name}_slot{i}_dark", [x, 0, -face + 0.001], [sw, sh, 0.001], look.slot_rgba, False)
        parts.append(dark)
    return parts


def installation_parts(params: SocketParams, look: SocketLook) -> tuple[list[Part], list[list[Part]]]:
    """The wall plate (or strip housing) and, per receptacle, its parts, all in the installation frame I:
    (plate parts, [receptacle parts, ...]). Each receptacle's face stands 4 mm proud of the plate."""
    size = look.plate_size()
    # Visual only: the slots' cavities run through it (a real plate has an opening there).
    plate = [_box("plate", [0, 0, -size[2] / 2 - 0.004], size, look.plate_rgba, collide=False)]
    receptacles = []
    for k, X_IR in enumerate(look.receptacle_poses()):
        parts = receptacle_parts(params, look, f"receptacle{k}")
        receptacles.append([dataclasses.replace(p, X=X_IR @ p.X) for p in parts])
    return plate, receptacles


def plug_parts(params: SocketParams, look: SocketLook) -> list[Part]:
    """The plug in its frame P: body in front (+z), blades behind along -z, cable stub out of the back."""
    bw, bh, bd = params.plug_body
    parts = [_box("plug_body", [0, 0, bd / 2], [bw, bh, bd], look.plug_rgba)]
    brass = [0.78, 0.64, 0.30, 1.0]
    for i, (x, width) in enumerate(
        ((-BLADE_SPACING / 2, HOT_BLADE_WIDTH), (BLADE_SPACING / 2, NEUTRAL_BLADE_WIDTH))
    ):
        blade = _box(
            f"plug_blade{i}", [x, 0, -BLADE_LENGTH / 2], [BLADE_THICKNESS, width, BLADE_LENGTH], brass
        )
        if params.blade_chamfer > 0 or params.blade_corner > 0:
            blade.collision_shape = chamfered_blade(
                width, params.blade_chamfer, params.blade_corner, blade.name
            )
        parts.append(blade)
    cable = Cylinder(params.cable_radius, params.cable_length)
    parts.append(
        Part("plug_cable", RigidTransform([0, 0, bd + params.cable_length / 2]), cable, look.plug_rgba, False)
    )
    return parts


def chamfered_blade(width: float, chamfer: float, corner: float, label: str) -> Convex:
    """A blade (its frame at its centre, the tip at -z) whose tip is cut at 45 degrees by ``chamfer``
    across its thickness and ``corner`` across its width [m]."""
    t, w, half = BLADE_THICKNESS / 2, width / 2, BLADE_LENGTH / 2
    c, k = min(chamfer, 0.9 * t), min(corner, 0.9 * w)
    corners = []
    for h in sorted({0.0, c, k, 2 * half}):  # the half thickness and width at h above the tip
        dx, dy = min(t, t - c + h), min(w, w - k + h)
        corners += [[sx * dx, sy * dy, -half + h] for sx in (-1, 1) for sy in (-1, 1)]
    return Convex(np.asfortranarray(np.array(corners, float).T), label)


def register_parts(plant, body, parts: list[Part], params: SocketParams, prefix: str = "") -> None:
    """Registers each part on ``body`` as visual geometry and, where it collides, as collision geometry
    with the socket's friction. The plant gives a body's visual geometry the body's index as its render
    label, so a label image tells each receptacle and the plug apart."""
    from pydrake.multibody.plant import CoulombFriction

    friction = CoulombFriction(params.friction, params.friction)
    for part in parts:
        name = f"{prefix}{part.name}"
        plant.RegisterVisualGeometry(body, part.X, part.shape, name, np.asarray(part.rgba, float))
        if part.collide:
            shape = part.collision_shape or part.shape
            plant.RegisterCollisionGeometry(body, part.X, shape, name, friction)
