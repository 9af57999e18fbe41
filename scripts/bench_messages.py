#!/usr/bin/env python3
"""Cost of turning the 500 Hz messages into bytes and back: rclpy vs ``go2_common.fast_cdr``.

For LowState, LowCmd, MpcOutput, EstimatedState and PolicyAction, four ways are
timed one call at a time with ``time.perf_counter_ns`` (after a warm-up):

* ``rclpy_encode``: record -> message (``go2_common.conversions``) -> ``serialize_message``,
  what a node did before publishing;
* ``rclpy_decode``: ``deserialize_message`` -> record (``conversions``), what a
  subscriber got from rclpy (whose own deserialisation happens on take);
* ``fast_encode`` / ``fast_decode``: the numpy codec, record <-> bytes.

The Go2's own messages (``go2_common.unitree_interface``, robot mode) are timed as
``UnitreeLowState`` / ``UnitreeLowCmd``: ``fast_encode`` / ``fast_decode`` (the CRC
included: each encode computes it, each decode checks it) against ``rclpy_deserialize``
(bytes -> unitree_go message, no record).

Plus ``fast_peek`` for MpcOutput: the tick read with the header and length checks
(``read_mpc_output_tick``: what the policy node does for the 9 in 10 outputs it
does not use).  Prints one JSON line: median and p99 per operation in
microseconds, the speed-up of the medians, and the 1-minute load average (the
numbers on a shared 2-core machine rise with its load).  Usage::

    python3 scripts/bench_messages.py [--calls 2000]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)

# Run inside the project environment (venv + workspace); sets it up on first use.
project_env.ensure_environment()

import numpy as np  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from go2_common import conversions as cv  # noqa: E402
from go2_common import fast_cdr as fc  # noqa: E402
from go2_common import unitree_interface as ui  # noqa: E402
from go2_common.rotations import rpy_to_quaternion  # noqa: E402
from go2_common.types import (EstimatedStateData, LowStateData, MotorCommand,  # noqa: E402
                              MpcOutputData, PolicyActionData)
from go2_msgs.msg import EstimatedState, LowCmd, LowState, MpcOutput, PolicyAction  # noqa: E402


def _records(rng: np.random.Generator) -> dict:
    n = rng.normal
    return {
        "LowState": LowStateData(tick=123456, stamp=246.912, q=n(size=12), dq=n(size=12),
                                 ddq=n(size=12), tau_est=n(size=12),
                                 quaternion=rpy_to_quaternion(n(size=3) * 0.1), gyroscope=n(size=3),
                                 accelerometer=n(size=3), rpy=n(size=3), foot_force=n(size=4),
                                 motor_mode=np.ones(12, int)),
        "LowCmd": MotorCommand(q=n(size=12), dq=n(size=12), kp=np.full(12, 28.0),
                               kd=np.full(12, 0.7), tau=n(size=12), tick=123456, stamp=246.912),
        "MpcOutput": MpcOutputData(
            tick=123456, stamp=246.912, tau_ff=n(size=12), q_ref=n(size=12), dq_ref=n(size=12),
            grf=n(size=(4, 3)), contact=np.array([1.0, 0.0, 0.0, 1.0]),
            phase_time_left=rng.uniform(0, 0.2, 4), foot_position_ref=n(size=(4, 3)),
            base_position_ref=n(size=3), base_rpy_ref=n(size=3) * 0.1,
            base_linear_velocity_ref=n(size=3), base_angular_velocity_ref=n(size=3),
            solve_time_ms=0.9, iterations=25, status=0),
        "EstimatedState": EstimatedStateData(
            tick=123456, stamp=246.912, position=n(size=3),
            quaternion=rpy_to_quaternion(n(size=3) * 0.1), rpy=n(size=3),
            linear_velocity_world=n(size=3), linear_velocity_body=n(size=3),
            angular_velocity_body=n(size=3), angular_velocity_world=n(size=3),
            foot_positions_world=n(size=(4, 3)), contact_probability=rng.uniform(0, 1, 4),
            covariance_diagonal=rng.uniform(0, 1e-3, 18), joint_positions=n(size=12)),
        "PolicyAction": PolicyActionData(tick=123450, stamp=246.9, action=n(size=12),
                                         inference_time_ms=0.6),
    }


#: name -> (msg type, record -> msg, msg -> record, fast encode, fast decode)
CODECS = {
    "LowState": (LowState, cv.lowstate_to_msg, cv.lowstate_from_msg, fc.encode_lowstate,
                 fc.decode_lowstate),
    "LowCmd": (LowCmd, cv.motor_command_to_lowcmd, cv.lowcmd_to_motor_command, fc.encode_lowcmd,
               fc.decode_lowcmd),
    "MpcOutput": (MpcOutput, cv.mpc_output_to_msg, cv.mpc_output_from_msg, fc.encode_mpc_output,
                  fc.decode_mpc_output),
    "EstimatedState": (EstimatedState, cv.estimated_state_to_msg, cv.estimated_state_from_msg,
                       fc.encode_estimated_state, fc.decode_estimated_state),
    "PolicyAction": (PolicyAction, cv.policy_action_to_msg, cv.policy_action_from_msg,
                     fc.encode_policy_action, fc.decode_policy_action),
}


def _time_us(fn, calls: int, warmup: int = 50) -> dict:
    for _ in range(warmup):
        fn()
    samples = np.empty(calls)
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for i in range(calls):
            t0 = clock()
            fn()
            samples[i] = clock() - t0
    finally:
        gc.enable()
    samples /= 1e3
    return {"median_us": round(float(np.median(samples)), 2),
            "p99_us": round(float(np.percentile(samples, 99)), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=2000, help="timed calls per operation")
    args = parser.parse_args()
    records = _records(np.random.default_rng(0))
    result: dict = {"bench": "messages", "calls": args.calls}
    for name, (msg_type, to_msg, from_msg, encode, decode) in CODECS.items():
        record = records[name]
        raw = serialize_message(to_msg(record))
        ops = {
            "rclpy_encode": lambda: serialize_message(to_msg(record)),
            "rclpy_decode": lambda: from_msg(deserialize_message(raw, msg_type)),
            "fast_encode": lambda: encode(record),
            "fast_decode": lambda: decode(raw),
        }
        if name == "MpcOutput":
            ops["fast_peek"] = lambda: fc.read_mpc_output_tick(raw)
        timings = {op: _time_us(fn, args.calls) for op, fn in ops.items()}
        timings["bytes"] = len(raw)
        timings["speedup_encode"] = round(timings["rclpy_encode"]["median_us"]
                                          / timings["fast_encode"]["median_us"], 1)
        timings["speedup_decode"] = round(timings["rclpy_decode"]["median_us"]
                                          / timings["fast_decode"]["median_us"], 1)
        result[name] = timings
    from unitree_go.msg import LowCmd as RobotLowCmd, LowState as RobotLowState  # noqa: PLC0415

    for name, msg_type, encode, decode, record in (
            ("UnitreeLowState", RobotLowState, lambda r: ui.encode_lowstate(r, 123456),
             lambda raw: ui.decode_lowstate(raw, 7, 1.5), records["LowState"]),
            ("UnitreeLowCmd", RobotLowCmd, ui.encode_lowcmd, ui.decode_lowcmd, records["LowCmd"])):
        raw = encode(record)
        timings = {"fast_encode": _time_us(lambda: encode(record), args.calls),
                   "fast_decode": _time_us(lambda: decode(raw), args.calls),
                   "rclpy_deserialize": _time_us(lambda: deserialize_message(raw, msg_type), args.calls),
                   "bytes": len(raw)}
        result[name] = timings
    result["loadavg_1min"] = round(os.getloadavg()[0], 2)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
