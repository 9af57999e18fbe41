"""The controllers the stack runs: one registry for every part that names them.

Each controller is defined by where the LLC's two inputs come from::

    tau = Kp (q_target - q) - Kd dq + tau_ff

* ``ours``        q_target = the policy's action, tau_ff = the MPC's (the paper's method)
* ``baseline``    q_target = the policy's action, tau_ff = 0
* ``baseline_dr`` as ``baseline``, trained with more domain randomisation
* ``mpc_pd``      q_target = the MPC's q_ref, tau_ff = the MPC's (no policy)
* ``ours_fe``     ``ours`` with the MPC's external-force estimate (beyond the paper:
                  ``ccmpc_node/disturbance.py``), its own column in the tables

The MPC runs for every controller: the policy observes its motion reference.  A
controller's ``variant`` is the LLC law and the trained policy it runs (its own name,
except for a variant of another controller such as ``ours_fe``); its
``ccmpc_overrides`` are CCMPC parameters (ROS names) set on top of the defaults.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class ControllerSpec:
    name: str
    label: str  #: as in the paper's tables
    needs_policy: bool  #: the targets come from a trained policy (policies/<name>/policy.pt)
    feedforward: bool  #: the LLC adds the MPC's tau_ff
    variant: str = ""  #: LLC law and policy (policies/<variant>/policy.pt); "" = name
    ccmpc_overrides: tuple[tuple[str, object], ...] = ()  #: (ROS parameter name, value)

    def __post_init__(self) -> None:
        if not self.variant:
            object.__setattr__(self, "variant", self.name)


_SPECS = (
    ControllerSpec("ours", "Ours", needs_policy=True, feedforward=True),
    ControllerSpec("baseline", "Baseline", needs_policy=True, feedforward=False),
    ControllerSpec("baseline_dr", "Baseline-DR", needs_policy=True, feedforward=False),
    ControllerSpec("mpc_pd", "MPC-PD", needs_policy=False, feedforward=True),
    ControllerSpec("ours_fe", "Ours + force est.", needs_policy=True, feedforward=True, variant="ours",
                   ccmpc_overrides=(("external_force.enabled", True),)),
)
#: name -> spec, in the order above.
REGISTRY: dict[str, ControllerSpec] = {spec.name: spec for spec in _SPECS}
#: Every controller name.
CONTROLLERS: tuple[str, ...] = tuple(REGISTRY)
#: The LLC laws (the controllers that are no variant of another).
LLC_VARIANTS: tuple[str, ...] = tuple(name for name, spec in REGISTRY.items() if spec.variant == name)
#: The controllers with a trained policy of their own (the training methods).
POLICY_CONTROLLERS: tuple[str, ...] = tuple(name for name in LLC_VARIANTS if REGISTRY[name].needs_policy)
#: Display labels.
LABELS: dict[str, str] = {name: spec.label for name, spec in REGISTRY.items()}


def spec(name: str) -> ControllerSpec:
    """The spec of controller ``name``; ValueError naming the known ones otherwise."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}") from None
