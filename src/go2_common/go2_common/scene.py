"""MuJoCo scene builder: the Go2 MJCF plus ground (flat, uneven or slope), payload, light.

Frames and conventions:

* World frame: z up, gravity -9.81 z (MuJoCo default).  The spawn point is the world
  origin; the ground surface passes through it for every terrain kind.
* Quaternions are MuJoCo's w-x-y-z everywhere in this module.
* Terrain kinds:
    - ``flat``: the plane z = 0.
    - ``uneven``: a height field of ``uneven_extent_m`` square, made of square cells
      of side ``uneven_cell_size_m`` whose heights are drawn uniformly from a
      seeded generator and rescaled so that max - min = ``uneven_height_range_m``
      exactly, centred on z = 0 (heights in [-range/2, +range/2]); a flat square of
      side ``uneven_flat_patch_m`` at z = 0 around the spawn point.
    - ``slope``: a plane through the origin tilted about the world y axis by
      ``slope_deg`` so it rises towards +x (surface z = x tan(slope)).  The robot
      spawns ON the slope: its base frame is rotated by the same tilt (nose up) and
      placed along the plane normal, so all four feet touch the plane at the default
      pose (see ``spawn_pose``).
* Contact parameters: the ground geom has priority 1 > robot geoms' 0, so a
  robot-ground contact takes the ground's friction (``set_ground_friction`` changes it
  at runtime) and condim 3.
* Payload: a body ``payload`` welded to ``base`` is always present (a box geom for
  viewing, no collision); its mass, inertia and position in the base frame are model
  parameters changed at runtime by ``set_payload`` without recompiling.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import mujoco
import numpy as np

from go2_common import constants as C

#: The robot MJCF shipped with this package.
GO2_MJCF_PATH = Path(__file__).resolve().parent / "model" / "go2.xml"

GROUND_GEOM_NAME = "ground"
HFIELD_NAME = "terrain"
PAYLOAD_BODY_NAME = "payload"
PAYLOAD_GEOM_NAME = "payload_box"

#: Grid points per terrain cell side: cells become flat-topped blocks whose edges are
#: ramps one grid spacing wide (MuJoCo interpolates a height field linearly).
_HFIELD_SAMPLES_PER_CELL = 4
#: Thickness of the solid below the lowest height-field point, m (MuJoCo "base").
_HFIELD_BASE_THICKNESS_M = 0.1


@dataclass
class TerrainConfig:
    """Ground geometry and friction.  Lengths in m, angles in degrees."""

    kind: Literal["flat", "uneven", "slope"] = "flat"
    #: Sliding friction coefficient of robot-ground contacts.
    friction: float = 1.0
    #: Peak-to-peak height of the uneven terrain (max - min), m.
    uneven_height_range_m: float = 0.05
    #: Seed of the uneven terrain's heights (same seed -> same terrain).
    uneven_seed: int = 0
    #: Side of one terrain cell (a block of constant height), m.
    uneven_cell_size_m: float = 0.2
    #: Side of the square height field centred on the spawn point, m.
    uneven_extent_m: float = 16.0
    #: Side of the flat square (z = 0) around the spawn point, m.
    uneven_flat_patch_m: float = 1.0
    #: Slope angle, degrees; the plane rises towards +x.
    slope_deg: float = 10.0

    def __post_init__(self) -> None:
        if self.kind not in ("flat", "uneven", "slope"):
            raise ValueError(f"terrain kind must be flat, uneven or slope, got {self.kind!r}")
        if not self.friction > 0:
            raise ValueError(f"friction must be > 0, got {self.friction}")
        if self.kind == "uneven":
            if not self.uneven_height_range_m > 0:
                raise ValueError("uneven_height_range_m must be > 0")
            if not 0 < self.uneven_cell_size_m < self.uneven_extent_m:
                raise ValueError("need 0 < uneven_cell_size_m < uneven_extent_m")
            if not 0 <= self.uneven_flat_patch_m < self.uneven_extent_m:
                raise ValueError("need 0 <= uneven_flat_patch_m < uneven_extent_m")
        if self.kind == "slope" and not -45.0 < self.slope_deg < 45.0:
            raise ValueError(f"slope_deg must be in (-45, 45), got {self.slope_deg}")


@dataclass
class SceneConfig:
    """Everything that goes into the compiled MuJoCo model of one experiment."""

    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    #: Physics time step, s (the motor PD law is recomputed every step).
    physics_dt: float = 0.002
    #: Payload mass at build time, kg (0 = no payload); changeable with set_payload.
    payload_mass_kg: float = 0.0
    #: Payload centre of mass in the base frame, m.
    payload_offset_base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Half extents of the payload box (for its inertia and its picture), m.
    payload_half_size_m: tuple[float, float, float] = (0.08, 0.06, 0.03)
    #: Viscous damping of the 12 leg joints, N m s/rad; None: the MJCF's (2, ``constants.JOINT_DAMPING``).
    joint_damping: float | None = None

    def __post_init__(self) -> None:
        if not 0 < self.physics_dt <= 0.01:
            raise ValueError(f"physics_dt must be in (0, 0.01] s, got {self.physics_dt}")
        if self.payload_mass_kg < 0:
            raise ValueError(f"payload_mass_kg must be >= 0, got {self.payload_mass_kg}")
        if len(self.payload_offset_base) != 3 or len(self.payload_half_size_m) != 3:
            raise ValueError("payload_offset_base and payload_half_size_m need 3 values")
        if min(self.payload_half_size_m) <= 0:
            raise ValueError("payload_half_size_m must be positive")
        if self.joint_damping is not None and not self.joint_damping >= 0:
            raise ValueError(f"joint_damping must be >= 0, got {self.joint_damping}")


# ----------------------------------------------------------------------------------
# Geometry helpers (pure numpy)
# ----------------------------------------------------------------------------------


def standing_base_height(joint_pos: np.ndarray = C.DEFAULT_JOINT_POSITIONS) -> float:
    """Base-origin height above flat ground, m, for a level base at ``joint_pos`` (12).

    Sagittal leg geometry: foot-centre depth below the thigh joint is
    ``L_thigh cos(q_thigh) + L_calf cos(q_thigh + q_calf)`` (hip angle 0 assumed for
    the front-right leg), plus the foot radius.  0.33331 m at the default pose.
    """
    q = np.asarray(joint_pos, dtype=float)
    thigh, calf = q[1], q[2]
    return float(
        C.THIGH_LENGTH * math.cos(thigh) + C.CALF_LENGTH * math.cos(thigh + calf) + C.FOOT_RADIUS
    )


def slope_rotation(slope_deg: float) -> np.ndarray:
    """Rotation (3, 3) world <- slope frame: about world y by -slope (rises towards +x)."""
    a = -math.radians(slope_deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def ground_frame(terrain: TerrainConfig) -> tuple[np.ndarray, np.ndarray]:
    """Ground frame at the spawn point: (rotation world <- ground (3, 3), quat w-x-y-z (4,)).

    Its z axis is the ground normal at the spawn point, its origin the world origin.
    """
    if terrain.kind == "slope":
        a = -math.radians(terrain.slope_deg)
        return slope_rotation(terrain.slope_deg), np.array([math.cos(a / 2), 0.0, math.sin(a / 2), 0.0])
    return np.eye(3), np.array([1.0, 0.0, 0.0, 0.0])


def spawn_pose(terrain: TerrainConfig, height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Base pose ``height_m`` above the ground at the spawn point, base aligned to the ground.

    Returns (position world (3,), quaternion w-x-y-z (4,)).  On a slope the base is
    tilted with the plane and displaced along its normal, so a pose standing on flat
    ground stands on the slope.
    """
    rot, quat = ground_frame(terrain)
    return rot @ np.array([0.0, 0.0, height_m]), quat


def generate_heightfield(terrain: TerrainConfig) -> tuple[np.ndarray, float]:
    """Deterministic height field of an ``uneven`` terrain.

    Returns ``(heights, half_extent)``: heights in m, shape (n, n), row i at
    y = -half + i * spacing, column j at x = -half + j * spacing (spacing = cell /
    4), relative to z = 0 (the spawn patch), with max - min = height range exactly.
    """
    half = terrain.uneven_extent_m / 2.0
    spacing = terrain.uneven_cell_size_m / _HFIELD_SAMPLES_PER_CELL
    n = int(round(terrain.uneven_extent_m / spacing)) + 1
    coords = np.linspace(-half, half, n)
    n_cells = int(math.ceil(terrain.uneven_extent_m / terrain.uneven_cell_size_m))
    rng = np.random.default_rng(terrain.uneven_seed)
    cell_heights = rng.uniform(0.0, 1.0, size=(n_cells, n_cells))
    cell_of = np.clip(((coords + half) / terrain.uneven_cell_size_m).astype(int), 0, n_cells - 1)
    unit = cell_heights[np.ix_(cell_of, cell_of)]  # [row = y, col = x]
    patch = terrain.uneven_flat_patch_m / 2.0
    in_patch = (np.abs(coords)[:, None] <= patch) & (np.abs(coords)[None, :] <= patch)
    outside = unit[~in_patch]
    # Rescale over the points outside the patch so the asked range holds exactly.
    unit = (unit - outside.min()) / (outside.max() - outside.min())
    heights = (unit - 0.5) * terrain.uneven_height_range_m
    heights[in_patch] = 0.0
    return heights, half


# ----------------------------------------------------------------------------------
# Scene assembly
# ----------------------------------------------------------------------------------


def box_inertia(mass: float, half_size: np.ndarray) -> np.ndarray:
    """Principal inertia (3,) of a solid box of ``mass`` kg and half extents (a, b, c) m."""
    a2, b2, c2 = np.square(half_size)
    return mass / 3.0 * np.array([b2 + c2, a2 + c2, a2 + b2])


def _add_ground(spec: mujoco.MjSpec, terrain: TerrainConfig) -> None:
    spec.add_texture(
        name="ground_checker", type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
        rgb1=[0.25, 0.3, 0.35], rgb2=[0.35, 0.4, 0.45],
    )
    material = spec.add_material(name="ground_material", texrepeat=[8, 8], reflectance=0.0)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "ground_checker"
    common = dict(
        name=GROUND_GEOM_NAME,
        # Torsional and rolling coefficients are unused with condim 3.
        friction=[terrain.friction, 0.005, 0.0001],
        condim=3, priority=1, contype=1, conaffinity=1, material="ground_material",
    )
    if terrain.kind == "uneven":
        heights, half = generate_heightfield(terrain)
        h_range = terrain.uneven_height_range_m
        # MuJoCo stores heights normalised to [0, 1] times size[2], above the geom z.
        spec.add_hfield(
            name=HFIELD_NAME, size=[half, half, h_range, _HFIELD_BASE_THICKNESS_M],
            nrow=heights.shape[0], ncol=heights.shape[1],
            userdata=((heights / h_range) + 0.5).ravel().tolist(),
        )
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=HFIELD_NAME,
            pos=[0.0, 0.0, -h_range / 2.0], **common,
        )
    else:
        _, quat = ground_frame(terrain)
        # size (0, 0, s): infinite plane; s is the rendering grid spacing.
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05], quat=quat.tolist(), **common
        )


def _add_payload(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    # The payload's CoM is its body origin (ipos 0, so MuJoCo's "same frame" flag stays
    # true); moving it means moving body_pos, which the kinematics reads every step.
    body = spec.body("base").add_body(name=PAYLOAD_BODY_NAME, pos=list(config.payload_offset_base))
    body.explicitinertial = True
    body.mass = config.payload_mass_kg
    body.inertia = box_inertia(config.payload_mass_kg, np.array(config.payload_half_size_m)).tolist()
    body.add_geom(
        name=PAYLOAD_GEOM_NAME, type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(config.payload_half_size_m), contype=0, conaffinity=0, group=1,
        rgba=[0.9, 0.6, 0.1, 1.0 if config.payload_mass_kg > 0 else 0.0],
    )


def build_scene_spec(config: SceneConfig | None = None) -> mujoco.MjSpec:
    """The scene as an (uncompiled) ``mujoco.MjSpec``; see the module docstring."""
    config = config or SceneConfig()
    spec = mujoco.MjSpec.from_file(str(GO2_MJCF_PATH))
    spec.modelname = f"go2_{config.terrain.kind}"
    spec.option.timestep = config.physics_dt
    spec.worldbody.add_light(
        name="sun", pos=[0.0, 0.0, 4.0], dir=[0.0, 0.0, -1.0],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
    )
    _add_ground(spec, config.terrain)
    _add_payload(spec, config)
    # Keyframe "home": standing at the default pose on this terrain's spawn point.
    pos, quat = spawn_pose(config.terrain, standing_base_height())
    spec.key("home").qpos = np.concatenate([pos, quat, C.DEFAULT_JOINT_POSITIONS]).tolist()
    return spec


def build_scene(config: SceneConfig | None = None) -> mujoco.MjModel:
    """Compile the scene of ``config`` (default: flat ground, no payload) to an MjModel."""
    model = build_scene_spec(config).compile()
    if config is not None and config.joint_damping is not None:
        model.dof_damping[6:] = config.joint_damping  # the legs' dofs, after the free joint's 6
    return model


def build_scene_xml(config: SceneConfig | None = None) -> str:
    """The scene as a self-contained MJCF string (height field inlined as ``elevation``)."""
    spec = build_scene_spec(config)
    spec.compile()  # to_xml needs a compiled spec
    return spec.to_xml()


# ----------------------------------------------------------------------------------
# Runtime changes (no recompilation)
# ----------------------------------------------------------------------------------


def set_ground_friction(model: mujoco.MjModel, mu: float) -> None:
    """Set the sliding friction coefficient of robot-ground contacts to ``mu`` (> 0).

    Takes effect at the next collision detection (next physics step).
    """
    if not (math.isfinite(mu) and mu > 0):
        raise ValueError(f"friction must be finite and > 0, got {mu}")
    model.geom_friction[model.geom(GROUND_GEOM_NAME).id, 0] = mu


def ground_friction(model: mujoco.MjModel) -> float:
    """Current sliding friction coefficient of the ground."""
    return float(model.geom_friction[model.geom(GROUND_GEOM_NAME).id, 0])


def set_payload(
    model: mujoco.MjModel,
    mass_kg: float,
    offset_base: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
    half_size_m: tuple[float, float, float] | None = None,
) -> None:
    """Give the payload body ``mass_kg`` (0 removes it) with its CoM at ``offset_base``.

    ``offset_base``: payload CoM in the base frame, m (3,).  The payload is a solid box
    (``half_size_m``, default: the geom's size).  Updates the model in place, then
    recomputes the model's derived constants (subtree masses, inverse weights) with
    ``mj_setConst`` on a scratch MjData, so a live MjData's state is left untouched;
    call ``mj_forward`` on it afterwards to refresh its derived quantities.
    """
    offset = np.asarray(offset_base, dtype=float)
    if not (math.isfinite(mass_kg) and mass_kg >= 0) or offset.shape != (3,) or not np.all(np.isfinite(offset)):
        raise ValueError(f"bad payload mass {mass_kg} / offset {offset_base}")
    body = model.body(PAYLOAD_BODY_NAME).id
    geom = model.geom(PAYLOAD_GEOM_NAME).id
    half = np.asarray(half_size_m if half_size_m is not None else model.geom_size[geom], dtype=float)
    model.body_mass[body] = mass_kg
    model.body_inertia[body] = box_inertia(mass_kg, half)
    model.body_pos[body] = offset
    model.geom_size[geom] = half
    model.geom_rgba[geom, 3] = 1.0 if mass_kg > 0 else 0.0  # hide an empty payload
    mujoco.mj_setConst(model, mujoco.MjData(model))


def total_mass(model: mujoco.MjModel) -> float:
    """Sum of all body masses, kg (robot plus payload)."""
    return float(np.sum(model.body_mass))


def with_terrain(config: SceneConfig, **terrain_changes) -> SceneConfig:
    """Copy of ``config`` with some terrain fields replaced (convenience for tests/tools)."""
    return dataclasses.replace(config, terrain=dataclasses.replace(config.terrain, **terrain_changes))
