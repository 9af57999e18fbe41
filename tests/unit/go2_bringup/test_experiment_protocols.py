"""Experiment protocols (go2_bringup.experiments.protocols) against hand-worked values."""

from __future__ import annotations

import dataclasses

import numpy as np

import pytest

from go2_bringup.experiments import protocols as P
from go2_common.scenario import parse_scenario


def test_push_schedule_starts_at_10_n_and_rises_5_n_every_5_s():
    levels = P.push_schedule(max_n=25.0)
    assert levels == [(2.5, 10.0), (7.5, 15.0), (12.5, 20.0), (17.5, 25.0)]
    # The paper's protocol up to PUSH_MAX_N = 130 N: (130 - 10) / 5 + 1 = 25 levels.
    assert len(P.push_schedule()) == 25


#: The protocols without their per-trial draws (exact schedules).
FIXED = P.ProtocolSettings(randomize=False)


def test_push_trial_is_one_run_of_continuous_pushes_along_the_direction():
    chains = P.chains_for("push", ["ours"], trials=1, seed=0, settings=P.ProtocolSettings(push_max_n=20.0, randomize=False))
    specs = [stage[0] for chain in chains for stage in chain]
    assert [s.condition for s in specs] == ["push(1,0)", "push(-1,0)", "push(0,1)"]
    back = specs[1]
    assert back.scenario == ("push:fx=-10,fy=0,t=2.5,frame=body", "push:fx=-15,fy=0,t=7.5,frame=body",
                             "push:fx=-20,fy=0,t=12.5,frame=body")
    assert back.duration_s == pytest.approx(17.5)  # last level starts at 12.5 s and lasts 5 s
    scenario = parse_scenario(list(back.scenario))
    assert [p.force for p in scenario.pushes] == [(-10.0, 0.0, 0.0), (-15.0, 0.0, 0.0), (-20.0, 0.0, 0.0)]
    assert all(p.duration_s is None and p.frame == "body" for p in scenario.pushes)
    assert P.push_frame(back) == "body"


@pytest.mark.parametrize("fall, expected", [
    (None, 20.0),   # held every level to the end of the run
    (14.0, 15.0),   # 10 N [2.5, 7.5) and 15 N [7.5, 12.5) done; fell during 20 N
    (12.5, 15.0),   # falling exactly at the end of the 15 N interval still holds it
    (12.4, 10.0),
    (5.0, 0.0),     # fell during the first level
])
def test_max_force_held_counts_whole_intervals_before_the_fall(fall, expected):
    spec = P.chains_for("push", ["ours"], 1, 0, P.ProtocolSettings(push_max_n=20.0, randomize=False))[2][0][0]  # (0, 1)
    assert P.max_force_held(spec, fall) == expected


def test_terrain_chains_escalate_per_controller_kind_and_trial():
    chains = P.chains_for("terrain", ["ours", "baseline"], trials=2, seed=3, settings=FIXED)
    assert len(chains) == 2 * 2 * 2
    uneven = chains[0]
    assert [stage[0].level for stage in uneven] == list(P.UNEVEN_HEIGHTS_M)
    first = uneven[0][0]
    assert first.scenario == ("uneven:h=0.03,seed=3000",)
    assert first.duration_s == pytest.approx(P.LOCOMOTION_START_S + 10.0)
    assert first.trial_id == "terrain/ours/uneven_0.03/trial00"
    assert [stage[0].level for stage in chains[1]] == list(P.SLOPES_DEG)


def test_payload_chain_has_one_stage_per_mass_with_all_trials():
    chains = P.chains_for("biased_payload", ["ours"], trials=3, seed=0, settings=FIXED)
    assert len(chains) == 1 and len(chains[0]) == len(P.PAYLOADS_KG)
    stage = chains[0][1]
    assert [s.trial for s in stage] == [0, 1, 2]
    assert stage[0].scenario == ("payload:kg=5,x=0,y=0.07,t=2.5",)
    assert stage[0].cmd_vel == (0.3, 0.0, 0.0)
    assert stage[2].seed == 2


def test_bringup_arguments_of_a_trial():
    spec = P.chains_for("payload", ["baseline"], 1, 0, FIXED)[0][0][0]
    assert spec.bringup_args() == ["--controller", "baseline", "--duration", "12.5", "--seed", "0",
                                   "--cmd-vel", "0.3", "0", "0", "--sensor-noise",
                                   "--scenario", "payload:kg=2.5,x=0,y=0,t=2.5"]


def test_repeats_of_a_condition_differ_in_seed_and_have_noise():
    # Lockstep runs are deterministic: repeats differ only through the noise seed.
    specs = [chain[0][0] for chain in P.chains_for("tracking", ["ours"], 3, seed=2)]
    assert [s.seed for s in specs] == [2000, 2001, 2002]
    assert all(s.sensor_noise and "--sensor-noise" in s.bringup_args() for s in specs)
    quiet = dataclasses.replace(specs[0], sensor_noise=False)
    assert "--sensor-noise" not in quiet.bringup_args()


def test_terrain_success_is_the_walking_criterion():
    spec = P.chains_for("terrain", ["ours"], 1, 0)[0][0][0]
    # 10 s of locomotion at 0.5 m/s: at least 0.5 * 0.5 m/s * 10 s = 2.5 m, heading within 30 deg.
    ok = {"status": "ok", "fell": False, "progress_m": 2.6, "heading_drift_deg": -29.0}
    assert P.trial_succeeded(spec, ok)
    assert not P.trial_succeeded(spec, {**ok, "progress_m": 2.4})
    assert not P.trial_succeeded(spec, {**ok, "heading_drift_deg": 31.0})
    assert not P.trial_succeeded(spec, {**ok, "fell": True})
    assert not P.trial_succeeded(spec, {**ok, "progress_m": None})
    assert not P.trial_succeeded(spec, {"status": "error"})


def _path(t, speed_x, yaw_deg=0.0):
    """A straight path at ``speed_x(t)`` m/s along world x (integrated), constant yaw."""
    x = np.concatenate([[0.0], np.cumsum(np.diff(t) * speed_x(t[:-1]))])
    return np.stack([x, np.zeros_like(x)], axis=1), np.full(t.size, np.radians(yaw_deg))


def test_level_walked_needs_half_the_speed_along_the_command_and_the_heading():
    t = np.arange(0.0, 20.0, 0.01)
    xy, yaw = _path(t, lambda s: np.where(s < 10.0, 0.5, 0.2))
    assert P.level_walked(t, xy, yaw, 2.5, 7.5, (0.5, 0.0, 0.0), 0.0)
    assert not P.level_walked(t, xy, yaw, 12.5, 17.5, (0.5, 0.0, 0.0), 0.0)  # 0.2 < 0.25 m/s
    # The command's direction is taken in the start heading: heading0 90 deg asks for +y.
    facing_y = np.full(t.size, np.radians(90.0))
    assert not P.level_walked(t, xy, facing_y, 2.5, 7.5, (0.5, 0.0, 0.0), np.radians(90.0))
    assert P.level_walked(t, xy, facing_y, 2.5, 7.5, (0.0, -0.5, 0.0), np.radians(90.0))  # +x: its right
    # Dragged backwards: negative progress never holds.
    back, _ = _path(t, lambda s: -0.5 + 0.0 * s)
    assert not P.level_walked(t, back, yaw, 2.5, 7.5, (0.5, 0.0, 0.0), 0.0)
    # Turned away by more than 30 deg at some point of the level.
    turning = np.radians(np.where(t > 5.0, 35.0, 0.0))
    assert not P.level_walked(t, xy, turning, 2.5, 7.5, (0.5, 0.0, 0.0), 0.0)
    assert not P.level_walked(t, xy, yaw, 30.0, 35.0, (0.5, 0.0, 0.0), 0.0)  # no samples


def test_max_force_walking_stops_at_the_first_level_not_walked():
    spec = P.chains_for("push", ["ours"], 1, 0, P.ProtocolSettings(push_max_n=20.0, randomize=False))[0][0][0]
    walked = {(2.5, 7.5): True, (7.5, 12.5): False, (12.5, 17.5): True}
    assert P.max_force_held(spec, None, walked=lambda a, b: walked[(a, b)]) == 20.0
    assert P.max_force_held(spec, 14.0, walked=lambda a, b: walked[(a, b)]) == 10.0
    assert P.max_force_held(spec, None) == 20.0


def test_a_stage_passes_when_any_trial_succeeded():
    stage = P.chains_for("payload", ["ours"], 2, 0)[0][0]
    ok = {"status": "ok", "fell": False, "progress_m": 3.0, "heading_drift_deg": 1.0}
    fell = {**ok, "fell": True}
    assert P.stage_passed([(stage[0], fell), (stage[1], ok)])
    assert not P.stage_passed([(stage[0], fell), (stage[1], {"status": "error"})])


def test_reduced_settings_keep_one_level_each():
    cfg = P.ProtocolSettings.reduced()
    counts = {e: sum(len(st) for ch in P.chains_for(e, ["ours"], 1, 0, cfg) for st in ch)
              for e in P.EXPERIMENTS}
    assert counts == {"tracking": 1, "push": 1, "terrain": 2, "payload": 1, "biased_payload": 1}


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="unknown experiment"):
        P.chains_for("swimming", ["ours"], 1, 0)
    with pytest.raises(ValueError, match="trials"):
        P.chains_for("tracking", ["ours"], 0, 0)


def test_trials_draw_friction_push_onset_and_payload_placement_from_their_seed():
    draws = [P.trial_draws(P._trial_seed(0, k)) for k in range(10)]
    assert draws == [P.trial_draws(P._trial_seed(0, k)) for k in range(10)]  # a rerun draws the same
    assert len({d.friction for d in draws}) == 10 and len({d.push_delay_s for d in draws}) == 10
    assert all(0.6 <= d.friction <= 1.0 and 0.0 <= d.push_delay_s < 0.4 for d in draws)
    assert all(max(map(abs, d.payload_offset_xy_m)) <= 0.01 for d in draws)
    # The draws reach the trials' scenarios.
    push = [ch[0][0] for ch in P.chains_for("push", ["ours"], 2, 0, P.ProtocolSettings(push_max_n=15.0))[:2]]
    assert all(0.9 <= d.motor_strength <= 1.1 and -180.0 <= d.initial_yaw_deg <= 180.0 for d in draws)
    assert len({d.initial_yaw_deg for d in draws}) == 10
    for spec, d in zip(push, draws):
        assert spec.scenario[:3] == (f"friction:mu={d.friction:g}", f"motors:strength={d.motor_strength:g}",
                                     f"start:yaw={d.initial_yaw_deg:g}")
        assert spec.scenario[3] == f"push:fx=10,fy=0,t={2.5 + d.push_delay_s:g},frame=body"
        assert spec.duration_s == pytest.approx(12.5 + d.push_delay_s)
    biased = P.chains_for("biased_payload", ["ours"], 1, 0)[0][0][0]
    x, y = draws[0].payload_offset_xy_m
    assert biased.scenario[0] == f"payload:kg=2.5,x={x:g},y={0.07 + y:g},t=2.5"
    tracking = P.chains_for("tracking", ["ours"], 1, 0)[0][0][0]
    d = draws[0]
    assert tracking.scenario == ("flat", f"friction:mu={d.friction:g}", f"motors:strength={d.motor_strength:g}",
                                 f"start:yaw={d.initial_yaw_deg:g}")
    slope = P.chains_for("terrain", ["ours"], 1, 0)[1][0][0]  # no start yaw on a slope
    assert not any(item.startswith("start:") for item in slope.scenario)


def test_the_engine_reaches_every_trial_s_bringup_and_mujoco_adds_no_option():
    default = P.chains_for("push", ["ours"], trials=1, seed=0)
    assert all(s.engine == "mujoco" and "--engine" not in s.bringup_args()
               for chain in default for stage in chain for s in stage)
    settings = dataclasses.replace(P.ProtocolSettings.reduced(), engine="pybullet")
    specs = [s for chain in P.chains_for("push", ["ours"], trials=1, seed=0, settings=settings)
             for stage in chain for s in stage]
    assert specs
    for s in specs:
        args = s.bringup_args()
        assert args[args.index("--engine") + 1] == "pybullet"
