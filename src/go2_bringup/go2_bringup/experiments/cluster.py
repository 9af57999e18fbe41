"""Trials on a Ray cluster: ``run_experiments.py --ray [ADDRESS]`` (docs/cluster.md).

Every node of the cluster offers *trial slots*: one Ray actor per slot
(``TrialSlot``), pinned to its node, that runs one ``bringup.py`` at a time.  A node
declares its slots with the custom resource ``go2_slot`` (``scripts/ray_node.py
--slots N``); a node without it gets one slot per ``CPUS_PER_TRIAL`` CPUs.

What crosses the network is Ray alone:

* DDS stays on the node: every slot claims a ROS domain id that is unique on its
  *machine* (a lock file per id, so two Ray nodes on one machine never share one)
  and runs its bringup with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
* The head sends the trial's spec (and the bytes of its CCMPC parameter file); the
  slot runs the trial in a scratch folder of its node and sends back the record,
  the series, the log and the bag, which the head files under its ``--out`` as a
  local run would, with ``ray_node_id`` added.

A slot whose node dies raises ``runner.SlotLost`` on the head: its trial goes to
another slot, and a finished trial, filed by the head, is never lost.
"""

from __future__ import annotations

import dataclasses
import errno
import fcntl
import hashlib
import json
import os
import shutil
import socket
import subprocess
import tempfile
from pathlib import Path

from go2_bringup.experiments import protocols as P
from go2_bringup.experiments import runner

#: Ray custom resource a node offers per trial slot (``ray start --resources``).
SLOT_RESOURCE = "go2_slot"
#: Marks a node started by ``scripts/ray_node.py``: its ``go2_slot`` count holds, 0 included
#: (Ray lists no resource of 0, so without the mark 0 slots would read as "not declared").
NODE_RESOURCE = "go2_node"
#: Slots of a node that declares no ``go2_slot``: one per this many CPUs (a lockstep
#: trial keeps about 1.3 cores busy on the 2-core development machine).
CPUS_PER_TRIAL = 2
#: ROS domain ids the slots claim, first to last: above ``runner.DOMAIN_ID_BASE`` and
#: the ``--jobs`` slots after it, within Fast DDS's 0-232.
DOMAIN_ID_FIRST, DOMAIN_ID_LAST = 120, 232
#: Machine-wide folder of the domain-id locks (one ``<id>.lock`` per claimed id).
DOMAIN_LOCK_DIR = Path(tempfile.gettempdir()) / "go2-ros-domains"
#: The folders under ``--out`` a slot's files may go to (``runner.TrialPaths``, but the record).
TRIAL_FOLDERS = ("series", "logs", "bags")
#: On a node, the repository the slots run (default: the head's path).
REPO_ROOT_ENV = "GO2_REPO_ROOT"
#: Ray's token authentication, on for every node and driver alike: Ray 2.60 turns it on
#: for a head it starts and leaves it off for a node that joins, which then cannot join.
AUTH_MODE_ENV, AUTH_MODE = "RAY_AUTH_MODE", "token"
#: Seconds the head waits for a slot beyond the trial's own time limit before it takes
#: the slot for lost (a node that hangs instead of dying).
RESULT_GRACE_S = 120.0
#: Seconds to wait for every slot to start (imports, a first ROS set-up check).
START_TIMEOUT_S = 300.0


def default_slots(cpus: int | None) -> int:
    """Trial slots of a node that declares none: one per ``CPUS_PER_TRIAL`` CPUs, at least one."""
    return max(1, int(cpus or CPUS_PER_TRIAL) // CPUS_PER_TRIAL)


class ClusterError(RuntimeError):
    """The cluster cannot run trials (no Ray, no node, a node on another revision...);
    the message says what to do."""


# ---------------------------------------------------------------- node side


def repo_revision(root: Path) -> str | None:
    """``<commit>`` plus, for a tree with uncommitted changes to the code, ``+<hash of
    the diff>``; None when ``root`` is no git checkout.  Only src/, scripts/ and config/
    count: a training run rewriting its progress file does not change what a trial runs."""
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, check=True, timeout=30).stdout.strip()
        diff = subprocess.run(["git", "-C", str(root), "diff", "HEAD", "--", "src", "scripts", "config"],
                              capture_output=True, check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return head + (f"+{hashlib.sha256(diff).hexdigest()[:12]}" if diff else "")


def claim_domain_id(lock_dir: Path = DOMAIN_LOCK_DIR, first: int = DOMAIN_ID_FIRST,
                    last: int = DOMAIN_ID_LAST) -> tuple[int, int]:
    """Claim the lowest free ROS domain id in ``first..last`` on this machine.

    Returns ``(domain_id, fd)``: the id is held while ``fd`` (an flock'ed lock file) is
    open, i.e. until the process exits or ``os.close(fd)``; a process that dies frees its
    id with it.  Raises ClusterError when every id is taken."""
    lock_dir.mkdir(parents=True, exist_ok=True)
    for domain_id in range(first, last + 1):
        fd = os.open(lock_dir / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES):
                continue
            raise
        return domain_id, fd
    raise ClusterError(f"every ROS domain id {first}-{last} on {socket.gethostname()} is claimed "
                       f"(locks in {lock_dir}): fewer slots on this machine")


class TrialSlot:
    """One trial slot on one node (a Ray actor: ``ray.remote(TrialSlot)``).

    ``repo_root`` / ``revision``: the head's repository and ``repo_revision``; the node
    runs its own checkout (``$GO2_REPO_ROOT``, else the same path) and refuses to start
    when that checkout is at another revision."""

    def __init__(self, repo_root: str, revision: str | None) -> None:
        import ray  # noqa: PLC0415

        root = Path(os.environ.get(REPO_ROOT_ENV) or repo_root)
        host = socket.gethostname()
        if not (root / "scripts" / "bringup.py").is_file():
            raise ClusterError(f"{host}: no checkout of the stack at {root} (set {REPO_ROOT_ENV} "
                               "when starting the node with scripts/ray_node.py)")
        mine = repo_revision(root)
        if revision and mine and mine != revision:
            raise ClusterError(f"{host}: the checkout at {root} is at {mine}, the head's at {revision}; "
                               "check out the same revision on every node")
        self._bringup = root / "scripts" / "bringup.py"
        self._domain_id, self._domain_fd = claim_domain_id()
        self._node_id = ray.get_runtime_context().get_node_id()
        self._host = host
        # DDS never leaves the node, whatever the node's shell had set.
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

    def info(self) -> dict:
        return {"node_id": self._node_id, "host": self._host, "domain_id": self._domain_id,
                "pid": os.getpid()}

    def run(self, spec: dict, params_yaml: bytes | None, record_bag: bool, sched: str | None) -> dict:
        """Run one trial (``spec``: ``asdict`` of a TrialSpec) and return its files:
        ``{"record", "node_id", "host", "scratch", "params_path", "files": {relpath: bytes}}``,
        relpaths under the trial's ``--out`` (``series/<id>.npz``, ``logs/<id>.log``,
        ``bags/<id>/...``).  The trial runs in a scratch folder of its own, removed after."""
        trial = P.TrialSpec.from_dict(spec)
        scratch = Path(tempfile.mkdtemp(prefix="go2-ray-trial-"))
        try:
            local, params_path = trial, None
            if trial.ccmpc_params:
                if params_yaml is None:
                    raise ClusterError(f"trial {trial.trial_id} names a CCMPC parameter file but none was sent")
                params_path = scratch / "ccmpc_params.yaml"
                params_path.write_bytes(params_yaml)
                local = dataclasses.replace(trial, ccmpc_params=str(params_path))
            record = runner.run_trial(local, scratch, 0, bringup=self._bringup, record_bag=record_bag,
                                      domain_base=self._domain_id, sched=sched)
            paths = runner.TrialPaths.of(scratch, trial)
            files: dict[str, bytes] = {}
            for path in (paths.series, paths.log):
                if path.is_file():
                    files[str(path.relative_to(scratch))] = path.read_bytes()
            if paths.bag.is_dir():
                for path in sorted(p for p in paths.bag.rglob("*") if p.is_file()):
                    files[str(path.relative_to(scratch))] = path.read_bytes()
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
        return {"record": record, "node_id": self._node_id, "host": self._host, "scratch": str(scratch),
                "params_path": str(params_path) if params_path else None, "files": files}


# ---------------------------------------------------------------- head side


def file_result(result: dict, spec: P.TrialSpec, out: Path) -> dict:
    """File a slot's result under ``out`` as ``runner.run_trial`` files a local run, and
    return the record: the head's spec, the head's paths in its command, ``ray_node_id``."""
    for rel, data in result["files"].items():
        parts = Path(rel).parts
        if Path(rel).is_absolute() or ".." in parts or not parts or parts[0] not in TRIAL_FOLDERS:
            raise ClusterError(f"a slot sent a file outside the trial folders: {rel!r}")
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    record = dict(result["record"])
    record["spec"] = spec.to_dict()
    swaps = [(result["params_path"], spec.ccmpc_params)] if result.get("params_path") else []
    swaps.append((result["scratch"], str(out)))  # after the parameter file, which lies in the scratch
    record["command"] = [_swap(a, swaps) for a in record.get("command", [])]
    if record.get("bag"):
        record["bag"] = str(runner.TrialPaths.of(out, spec).bag)
    record["ray_node_id"], record["ray_node"] = result["node_id"], result["host"]
    runner.write_record(runner.TrialPaths.of(out, spec).record, record)
    return record


def _swap(arg: str, swaps: list[tuple[str, str]]) -> str:
    for old, new in swaps:
        arg = arg.replace(old, new)
    return arg


@dataclasses.dataclass
class Slot:
    handle: object  #: the TrialSlot actor
    node_id: str
    host: str
    domain_id: int


class RayTrials:
    """The head's side: connect, start the slots, run trials on them (``trial_fn`` of
    ``runner.run_chains``, slot k = ``slots[k]``)."""

    def __init__(self, address: str | None, repo_root: Path, *, record_bag: bool = True,
                 sched: str | None = None) -> None:
        # Before Ray is imported: it reads its settings then.
        os.environ.setdefault(AUTH_MODE_ENV, AUTH_MODE)
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        try:
            import ray  # noqa: PLC0415
        except ImportError as exc:
            raise ClusterError("Ray is not installed in this environment (requirements/base.lock "
                               "pins it; run scripts/bringup.py --setup-only)") from exc
        self._ray = ray
        self.record_bag, self.sched = record_bag, sched
        try:
            if address:
                ray.init(address=address, logging_level="WARNING", log_to_driver=False)
            else:
                ray.init(logging_level="WARNING", log_to_driver=False, include_dashboard=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise ClusterError(f"cannot reach a Ray cluster at {address}: {exc} (start its head with "
                               "scripts/ray_node.py --head)") from exc
        self.slots = self._start_slots(repo_root, repo_revision(repo_root))

    def _start_slots(self, repo_root: Path, revision: str | None) -> list[Slot]:
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy  # noqa: PLC0415

        actor = self._ray.remote(TrialSlot)
        handles = []
        for node in self._ray.nodes():
            if not node.get("Alive"):
                continue
            res = node.get("Resources", {})
            declared = NODE_RESOURCE in res or SLOT_RESOURCE in res
            count = int(res.get(SLOT_RESOURCE, 0)) if declared else default_slots(res.get("CPU"))
            options = {"scheduling_strategy": NodeAffinitySchedulingStrategy(node["NodeID"], soft=False),
                       "num_cpus": 0, "max_restarts": 0}
            if count and declared:
                options["resources"] = {SLOT_RESOURCE: 1}
            handles += [(node, actor.options(**options).remote(str(repo_root), revision))
                        for _ in range(count)]
        if not handles:
            raise ClusterError("the Ray cluster has no trial slot: no live node, or every node was "
                               "started with --slots 0")
        slots = []
        for node, handle in handles:
            try:
                info = self._ray.get(handle.info.remote(), timeout=START_TIMEOUT_S)
            except Exception as exc:  # noqa: BLE001 - Ray wraps the node's error; say which node
                raise ClusterError(f"node {node['NodeManagerAddress']} ({node['NodeID'][:8]}) cannot "
                                   f"start a trial slot: {_cause(exc)}") from exc
            slots.append(Slot(handle, info["node_id"], info["host"], info["domain_id"]))
        return slots

    def run_trial(self, spec: P.TrialSpec, out: Path, slot: int) -> dict:
        """Run ``spec`` on ``slots[slot]`` and file its result; raises runner.SlotLost."""
        from ray import exceptions as rx  # noqa: PLC0415

        s = self.slots[slot]
        params = Path(spec.ccmpc_params).read_bytes() if spec.ccmpc_params else None
        limit = runner.TIMEOUT_STARTUP_S + runner.TIMEOUT_PER_SIM_S * spec.duration_s + RESULT_GRACE_S
        ref = s.handle.run.remote(dataclasses.asdict(spec), params, self.record_bag, self.sched)
        try:
            result = self._ray.get(ref, timeout=limit)
        except rx.GetTimeoutError as exc:
            self._ray.kill(s.handle)
            raise runner.SlotLost(f"slot on {s.host} ({s.node_id[:8]}) gave no answer in {limit:.0f} s") from exc
        except (rx.RayActorError, rx.ActorUnavailableError) as exc:
            raise runner.SlotLost(f"slot on {s.host} ({s.node_id[:8]}) lost: {_cause(exc)}") from exc
        return file_result(result, spec, out)

    def shutdown(self) -> None:
        for s in self.slots:
            try:
                self._ray.kill(s.handle)
            except Exception:  # noqa: BLE001 - a slot of a dead node is gone already
                pass
        self._ray.shutdown()


def _cause(exc: BaseException) -> str:
    """The first line of what went wrong on the node, without Ray's wrapping."""
    inner = getattr(exc, "cause", None) or exc
    text = str(inner).strip().splitlines()
    return f"{type(inner).__name__}: {text[-1] if text else ''}"


# ---------------------------------------------------------------- scripts/ray_node.py


def node_parser():
    import argparse  # noqa: PLC0415

    p = argparse.ArgumentParser(prog="ray_node.py", description="Start or stop this machine's Ray node "
                                "for run_experiments.py --ray (docs/cluster.md).")
    role = p.add_mutually_exclusive_group(required=True)
    role.add_argument("--head", action="store_true", help="start the cluster's head node")
    role.add_argument("--address", metavar="HEAD:PORT", help="join the cluster whose head is at HEAD:PORT")
    role.add_argument("--stop", action="store_true", help="stop every Ray node of this machine (ray stop)")
    p.add_argument("--port", type=int, default=6379, help="the head's port (--head)")
    p.add_argument("--slots", type=int, default=None,
                   help=f"trials this node runs at once (custom resource {SLOT_RESOURCE}; 0: none, e.g. a "
                        f"head that only coordinates); default: one per {CPUS_PER_TRIAL} CPUs")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs the node offers Ray (default: all)")
    p.add_argument("--node-ip-address", default=None,
                   help="the address other nodes reach this one at (127.0.0.1 for a cluster on one machine)")
    p.add_argument("--object-store-memory", type=int, default=None, metavar="BYTES",
                   help="Ray's shared-memory object store (default: Ray's, 30%% of RAM); a trial's "
                        "record and bag pass through it (about 10 MB)")
    p.add_argument("--block", action="store_true",
                   help="stay in the foreground (Ctrl-C or a kill of this process stops the node)")
    return p


def ray_start_command(args, ray_cli: str = "ray") -> list[str]:
    """The ``ray start`` command line of ``node_parser`` arguments (``--stop``: ``ray stop``)."""
    if args.stop:
        return [ray_cli, "stop"]
    slots = args.slots if args.slots is not None else default_slots(args.num_cpus or os.cpu_count())
    if slots < 0:
        raise ClusterError("--slots must be >= 0")
    cmd = [ray_cli, "start", "--disable-usage-stats", "--resources",
           json.dumps({NODE_RESOURCE: 1, SLOT_RESOURCE: slots})]
    cmd += ["--head", "--port", str(args.port), "--include-dashboard=false"] if args.head else \
        ["--address", args.address]
    for flag, value in (("--num-cpus", args.num_cpus), ("--node-ip-address", args.node_ip_address),
                        ("--object-store-memory", args.object_store_memory)):
        if value is not None:
            cmd += [flag, str(value)]
    if args.block:
        cmd.append("--block")
    return cmd


def node_main(argv: list[str]) -> int:
    import sys  # noqa: PLC0415

    args = node_parser().parse_args(argv)
    ray_cli = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")
    if ray_cli is None:
        print("ray_node: no 'ray' command in this environment (requirements/base.lock pins Ray; run "
              "scripts/bringup.py --setup-only)", file=sys.stderr)
        return 2
    try:
        cmd = ray_start_command(args, ray_cli)
    except ClusterError as exc:
        print(f"ray_node: {exc}", file=sys.stderr)
        return 2
    # The project environment (scripts/ray_node.py) sets $GO2_REPO_ROOT: the node's trials
    # run this checkout.  Ray's usage statistics stay off.
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    env.setdefault(AUTH_MODE_ENV, AUTH_MODE)
    if args.head and env[AUTH_MODE_ENV] == AUTH_MODE:
        # The cluster's shared secret (~/.ray/auth_token, made once); other machines need a copy.
        made = subprocess.run([ray_cli, "get-auth-token", "--generate"], env=env, capture_output=True,
                              text=True, check=False)
        if made.returncode != 0:
            print(f"ray_node: no Ray auth token: {made.stderr.strip()}", file=sys.stderr)
            return 2
    print("ray_node: " + " ".join(cmd), flush=True)
    os.execve(cmd[0], cmd, env)
    return 0  # not reached
