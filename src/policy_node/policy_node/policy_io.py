"""Exported policies: a TorchScript actor plus the metadata the node needs to use it.

``policy.pt`` is ``torch.jit.script`` of rsl-rl-lib's export module of the actor
(``MLPModel.as_jit()``: observation (B, 65) float32 -> raw action (B, 12), the
Gaussian's mean), saved with the extra file ``policy_meta.json``:

    format                 1
    method                 ours | baseline | baseline_dr
    obs_dim, num_actions   65, 12
    observation            ObservationConfig fields (scales, clip)
    action                 ActionConfig fields (action_scale, clip_actions)
    default_joint_positions the q_default of the observation and action mapping
    command_range          [[vx min, max], [vy ...], [wz ...]] of the training grid
    policy_dt, kp, kd      0.02 s, 28, 1
    ...                    training facts (iterations, env steps, dataset sha256, seed)

The node rebuilds ``ObservationConfig`` / ``ActionConfig`` from the metadata, so
a policy is always fed the observation it was trained on.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from go2_common import constants as C
from policy_node.action import ActionConfig
from policy_node.observation import OBS_DIM, ObservationConfig

META_FILE = "policy_meta.json"
FORMAT_VERSION = 1


class PolicyLoadError(RuntimeError):
    """The policy file is missing, unreadable or does not match this code's observation."""


def policy_meta(method: str, observation: ObservationConfig, action: ActionConfig,
                command_range, **extra: Any) -> dict[str, Any]:
    return {
        "format": FORMAT_VERSION,
        "method": method,
        "obs_dim": OBS_DIM,
        "num_actions": C.NUM_JOINTS,
        "observation": dataclasses.asdict(observation),
        "action": dataclasses.asdict(action),
        "default_joint_positions": C.DEFAULT_JOINT_POSITIONS.tolist(),
        "command_range": [list(map(float, r)) for r in command_range],
        "policy_dt": C.POLICY_DT,
        "kp": C.LLC_KP,
        "kd": C.LLC_KD,
        **extra,
    }


@contextlib.contextmanager
def _no_jit_deprecation():
    """torch 2.13 marks TorchScript deprecated (in favour of torch.export); it is still the
    self-contained format the node loads without the training code, so silence just that."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, message=r".*torch\.jit.*")
        yield


def make_actor(hidden_dims=(512, 256, 128), activation: str = "elu", init_std: float = 1.0,
               seed: int | None = None):
    """A freshly initialised rsl-rl-lib actor ``MLPModel`` (65 -> 12, Gaussian output), as PPO builds it."""
    from rsl_rl.models import MLPModel  # noqa: PLC0415
    from tensordict import TensorDict  # noqa: PLC0415

    if seed is not None:
        torch.manual_seed(seed)
    obs = TensorDict({"policy": torch.zeros(1, OBS_DIM)}, batch_size=[1])
    return MLPModel(obs, {"actor": ["policy"]}, "actor", C.NUM_JOINTS, hidden_dims=list(hidden_dims),
                    activation=activation,
                    distribution_cfg={"class_name": "GaussianDistribution", "init_std": init_std})


def export_policy(actor, path: str | Path, meta: dict[str, Any]) -> Path:
    """Script ``actor`` (an rsl-rl-lib ``MLPModel``) to TorchScript at ``path`` with ``meta``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    module = actor.as_jit()
    module.to("cpu")
    module.eval()
    tmp = path.with_name(path.name + ".tmp")
    with _no_jit_deprecation():
        scripted = torch.jit.script(module)
        torch.jit.save(scripted, str(tmp), _extra_files={META_FILE: json.dumps(meta, sort_keys=True)})
    tmp.replace(path)
    return path


@dataclasses.dataclass
class LoadedPolicy:
    module: torch.jit.ScriptModule
    meta: dict[str, Any]
    observation: ObservationConfig
    action: ActionConfig

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Raw actions (B, 12) float64 of observations (B, 65) (or (12,) of (65,))."""
        x = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))
        single = x.ndim == 1
        with torch.inference_mode():
            y = self.module(x[None] if single else x)
        out = y.numpy().astype(np.float64)
        return out[0] if single else out


def load_policy(path: str | Path) -> LoadedPolicy:
    """Load ``policy.pt`` and check its metadata against this code (see the module docstring).

    Raises:
        PolicyLoadError: missing/unreadable file, or a metadata mismatch (format,
            dimensions, default pose).
    """
    path = Path(path)
    if not path.is_file():
        raise PolicyLoadError(f"policy file not found: {path}")
    extra = {META_FILE: ""}
    try:
        with _no_jit_deprecation():
            module = torch.jit.load(str(path), map_location="cpu", _extra_files=extra)
    except Exception as exc:  # noqa: BLE001 - torch raises many kinds
        raise PolicyLoadError(f"cannot load TorchScript policy {path}: {exc}") from exc
    try:
        meta = json.loads(extra[META_FILE]) if extra[META_FILE] else {}
    except ValueError as exc:
        raise PolicyLoadError(f"{path}: unreadable {META_FILE}: {exc}") from exc
    if meta.get("format") != FORMAT_VERSION:
        raise PolicyLoadError(f"{path}: metadata format {meta.get('format')!r}, expected {FORMAT_VERSION}")
    if meta.get("obs_dim") != OBS_DIM or meta.get("num_actions") != C.NUM_JOINTS:
        raise PolicyLoadError(f"{path}: policy is {meta.get('obs_dim')} -> {meta.get('num_actions')}, "
                              f"expected {OBS_DIM} -> {C.NUM_JOINTS}")
    if not np.allclose(meta.get("default_joint_positions", []), C.DEFAULT_JOINT_POSITIONS):
        raise PolicyLoadError(f"{path}: trained with another default pose")
    try:
        obs_cfg = ObservationConfig(**{k: (tuple(v) if isinstance(v, list) else v)
                                       for k, v in meta["observation"].items()})
        act_cfg = ActionConfig(**meta["action"])
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyLoadError(f"{path}: bad observation/action metadata: {exc}") from exc
    module.eval()
    return LoadedPolicy(module=module, meta=meta, observation=obs_cfg, action=act_cfg)


def resolve_policy_path(policy: str, policy_path: str = "") -> Path:
    """The policy file the node loads: ``policy_path`` if given, else ``policies/<policy>/policy.pt``.

    ``policies/`` is looked up in the repository (``$GO2_REPO_ROOT/src/policy_node``,
    where training installs policies), in the package's share directory (a colcon
    install copies the committed policies there) and next to this package's source.

    Raises:
        PolicyLoadError: nothing found (the message lists where it looked).
    """
    if policy_path:
        p = Path(policy_path).expanduser()
        if not p.is_file():
            raise PolicyLoadError(f"policy_path {p} does not exist")
        return p
    rel = Path("policies") / policy / "policy.pt"
    candidates = []
    root = os.environ.get("GO2_REPO_ROOT")
    if root:
        candidates.append(Path(root) / "src" / "policy_node" / rel)
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        candidates.append(Path(get_package_share_directory("policy_node")) / rel)
    except Exception:  # noqa: BLE001 - not installed / no ament index: skip
        pass
    candidates.append(Path(__file__).resolve().parents[1] / rel)
    for c in candidates:
        if c.is_file():
            return c
    raise PolicyLoadError(f"no trained policy {policy!r}: looked for {', '.join(map(str, candidates))}; "
                          f"train it with `python3 scripts/train_policy.py --method {policy}` or set policy_path")
