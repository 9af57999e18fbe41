"""Scene builder: terrains, friction, payload, XML export."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from go2_common import constants as C
from go2_common import scene as S
from go2_common.mujoco_indexing import build_indices


def _uneven(seed: int, height_range: float = 0.06) -> S.SceneConfig:
    return S.SceneConfig(
        terrain=S.TerrainConfig(kind="uneven", uneven_seed=seed, uneven_height_range_m=height_range,
                                uneven_extent_m=4.0, uneven_cell_size_m=0.2)
    )


def _ray_height(model, data, x: float, y: float) -> float:
    """Ground height at (x, y) by casting a ray straight down from z = 1 m."""
    geom = np.zeros(1, dtype=np.int32)
    dist = mujoco.mj_ray(model, data, np.array([x, y, 1.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
    assert geom[0] == model.geom(S.GROUND_GEOM_NAME).id
    return 1.0 - dist


def test_standing_base_height_matches_constants_formula():
    expected = 0.213 * (math.cos(0.8) + math.cos(0.7)) + 0.022
    assert S.standing_base_height() == pytest.approx(expected, abs=1e-12)
    assert S.standing_base_height() == pytest.approx(0.3333, abs=1e-4)


def test_uneven_terrain_is_deterministic_per_seed():
    a, _ = S.generate_heightfield(_uneven(7).terrain)
    b, _ = S.generate_heightfield(_uneven(7).terrain)
    c, _ = S.generate_heightfield(_uneven(8).terrain)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    m1, m2 = S.build_scene(_uneven(7)), S.build_scene(_uneven(7))
    np.testing.assert_array_equal(m1.hfield_data, m2.hfield_data)


def test_uneven_terrain_height_range_and_spawn_patch():
    cfg = _uneven(3, height_range=0.08)
    heights, half = S.generate_heightfield(cfg.terrain)
    assert heights.max() - heights.min() == pytest.approx(0.08, abs=1e-12)
    assert heights.max() == pytest.approx(0.04) and heights.min() == pytest.approx(-0.04)
    model = S.build_scene(cfg)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    # The compiled geometry (not just our array) has the asked heights: ray casts at
    # grid points away from the robot, including the extreme cells.
    n = heights.shape[0]
    coords = np.linspace(-half, half, n)
    for i, j in [np.unravel_index(np.argmax(heights), heights.shape),
                 np.unravel_index(np.argmin(heights), heights.shape), (3, n - 4), (n - 2, 5)]:
        x, y = coords[j], coords[i]  # rows are y, columns x
        if abs(x) < 0.6 and abs(y) < 0.6:
            continue
        assert _ray_height(model, data, x, y) == pytest.approx(heights[i, j], abs=1e-5)
    # Flat patch at z = 0 around the spawn point (rays beside the robot's feet).
    for x, y in [(0.45, 0.45), (-0.45, 0.3), (0.0, -0.45)]:
        assert _ray_height(model, data, x, y) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("slope_deg", [8.0, 15.0, -5.0])
def test_slope_angle_from_plane_normal_and_robot_spawns_on_it(slope_deg):
    cfg = S.SceneConfig(terrain=S.TerrainConfig(kind="slope", slope_deg=slope_deg))
    model = S.build_scene(cfg)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    normal = data.geom_xmat[model.geom(S.GROUND_GEOM_NAME).id].reshape(3, 3)[:, 2]
    assert math.degrees(math.acos(normal[2])) == pytest.approx(abs(slope_deg), abs=1e-9)
    assert normal[0] * slope_deg < 0  # rises towards +x for a positive slope
    # The home keyframe stands on the plane: foot centres one foot radius above it.
    ix = build_indices(model)
    distances = data.geom_xpos[ix.foot_geom_ids] @ normal  # plane passes through the origin
    np.testing.assert_allclose(distances, C.FOOT_RADIUS, atol=1e-3)


def test_ground_friction_set_at_build_and_at_runtime():
    model = S.build_scene(S.SceneConfig(terrain=S.TerrainConfig(friction=0.7)))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    assert data.ncon >= 4
    assert all(data.contact[i].friction[0] == pytest.approx(0.7) for i in range(data.ncon))
    S.set_ground_friction(model, 0.35)
    assert S.ground_friction(model) == 0.35
    mujoco.mj_forward(model, data)  # contacts are re-detected with the new value
    assert all(data.contact[i].friction[0] == pytest.approx(0.35) for i in range(data.ncon))
    with pytest.raises(ValueError):
        S.set_ground_friction(model, float("nan"))


def test_payload_changes_total_mass_by_exactly_its_mass():
    model = S.build_scene()
    data = mujoco.MjData(model)
    base = model.body("base").id
    m0 = S.total_mass(model)
    assert model.body_subtreemass[base] == pytest.approx(m0)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    com0 = data.subtree_com[base].copy()
    offset = np.array([0.05, -0.02, 0.08])
    S.set_payload(model, 2.5, offset)
    assert S.total_mass(model) - m0 == pytest.approx(2.5, abs=1e-12)
    assert mujoco.mj_getTotalmass(model) == pytest.approx(m0 + 2.5, abs=1e-12)
    assert model.body_subtreemass[base] == pytest.approx(m0 + 2.5, abs=1e-12)  # mj_setConst ran
    mujoco.mj_forward(model, data)
    # Robot CoM moves to the mass-weighted mean with the payload at base + offset (level base).
    payload_world = data.qpos[0:3] + offset
    np.testing.assert_allclose(data.subtree_com[base], (m0 * com0 + 2.5 * payload_world) / (m0 + 2.5), atol=1e-12)
    S.set_payload(model, 0.0)
    assert S.total_mass(model) == pytest.approx(m0, abs=1e-12)
    assert model.body_subtreemass[base] == pytest.approx(m0, abs=1e-12)


def test_payload_at_build_time():
    cfg = S.SceneConfig(payload_mass_kg=1.5, payload_offset_base=(0.0, 0.0, 0.07))
    assert S.total_mass(S.build_scene(cfg)) == pytest.approx(S.total_mass(S.build_scene()) + 1.5)


def test_scene_xml_round_trip():
    for cfg in (S.SceneConfig(), _uneven(1), S.SceneConfig(terrain=S.TerrainConfig(kind="slope"))):
        direct = S.build_scene(cfg)
        loaded = mujoco.MjModel.from_xml_string(S.build_scene_xml(cfg))
        assert loaded.nbody == direct.nbody and loaded.ngeom == direct.ngeom
        assert loaded.opt.timestep == direct.opt.timestep
        # The XML stores heights as text with ~6 significant digits.
        np.testing.assert_allclose(loaded.hfield_data, direct.hfield_data, atol=1e-5)


def test_physics_dt_is_applied():
    assert S.build_scene(S.SceneConfig(physics_dt=0.001)).opt.timestep == 0.001


@pytest.mark.parametrize(
    "kwargs",
    [dict(kind="rocky"), dict(friction=0.0), dict(kind="uneven", uneven_height_range_m=0.0),
     dict(kind="slope", slope_deg=60.0)],
)
def test_bad_terrain_config_is_rejected(kwargs):
    with pytest.raises(ValueError):
        S.TerrainConfig(**kwargs)


def test_joint_damping_is_the_mjcfs_unless_given_and_only_the_legs_change():
    from pathlib import Path

    mjcf = mujoco.MjModel.from_xml_path(str(Path(S.__file__).parent / "model" / "go2.xml"))
    default = S.build_scene(S.SceneConfig())
    np.testing.assert_array_equal(default.dof_damping, mjcf.dof_damping)
    assert set(mjcf.dof_damping[6:]) == {2.0}  # the MJCF's default class: damping="2"
    robot = S.build_scene(S.SceneConfig(joint_damping=0.1))
    np.testing.assert_array_equal(robot.dof_damping[6:], np.full(12, 0.1))
    np.testing.assert_array_equal(robot.dof_damping[:6], mjcf.dof_damping[:6])  # the free joint
    with pytest.raises(ValueError, match="joint_damping"):
        S.SceneConfig(joint_damping=-1.0)
