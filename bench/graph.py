"""One timed run of the node graph, from the colcon install, with a probe on ``ipk/joint_command``.

What is measured, and why it is the latency from the sensor samples to the
joint target: ``fps`` stamps each program point with its clock's time t (the
stamp is taken in the timer callback, before the point is computed and
published). ``cmt`` pairs that target with the navigation and gyro
measurements *at the same stamp t* (interpolated between, or extrapolated
from, the samples around t) and publishes P* with stamp t; ``ipk`` publishes
the joint target q* with stamp t again. So ``arrival of q* - header.stamp``
at a probe subscribed to ``ipk/joint_command`` is the age of the nav/gyro
state (and of the program point) that the joint target was computed from,
when it is ready for the plant: fps work, three transport hops (fps/target,
cmt/target, ipk/joint_command) and the CMT and IPK work.

The plant's own receipt of each command is not observable from outside
``arm_plant`` (it publishes no per-command stamp). The probe is a second
subscriber of the same topic with the same QoS, so its arrival is the
plant's arrival but for the plant's own executor delays. The plant's
joint-command counter in its ``status`` is compared with the probe's count
instead: the fraction of commands the plant got (its timer catching up with
the 1 kHz grid can hold its executor long enough for the keep-last-10 command
queue to overflow). The window opens once both joint commands and the
plant's ``joint_states`` flow, plus :data:`WARMUP`.

Lost and late: ``fps`` should publish ``rate`` targets per second; the
expected count in the window is window length x rate (fps's timer skips
periods it is too late for, so a saturated fps shows as lost targets).
Received = distinct stamps of joint commands in the window. A target is
late when its latency exceeds one input period per hop (3 periods): a stage
that needs more than a period per sample falls behind and queues. The
count above one period is reported as well.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

import numpy as np
import yaml
from common import (
    PYTHON,
    REPO,
    Proc,
    Stats,
    cpu_seconds,
    domain_id,
    executable,
    namespace,
    ros_env,
    start,
    stats,
    stop,
)
from probe import load_listen, load_plant_status

from uvm_correction.params_file import keyed_under

LAYOUTS: dict[str, tuple[tuple[str, ...], ...]] = {
    "processes": (("nav_gyro_sim",), ("fps",), ("cmt",), ("ipk",), ("arm_plant",)),
    "composed2": (("nav_gyro_sim",), ("fps",), ("cmt", "ipk"), ("arm_plant",)),
    "composed3": (("nav_gyro_sim",), ("fps",), ("cmt", "ipk", "arm_plant")),
    "composed4": (("nav_gyro_sim", "fps", "cmt", "ipk"), ("arm_plant",)),
    "composed5": (("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant"),),
}
"""Processes of each layout: one node each, or several in one ``composed`` process. A composed
process serves the topics between its nodes in-process; the layout's name with :data:`DDS_SUFFIX`
runs it with ``--no-intra-process`` (every topic through DDS)."""
DDS_SUFFIX = "-dds"


def layout_groups(layout: str) -> tuple[tuple[tuple[str, ...], ...], list[str]]:
    """The process groups of ``layout`` and the extra ``composed`` options; KeyError if unknown."""
    if layout.endswith(DDS_SUFFIX):
        return LAYOUTS[layout[: -len(DDS_SUFFIX)]], ["--no-intra-process"]
    return LAYOUTS[layout], []


HOPS = 3
"""Transport hops from fps to the probe: fps/target, cmt/target, ipk/joint_command."""
SETTLE = 4.0
"""[s] from launch to the program's start_time (discovery, imports)."""
WARMUP = 2.0
"""[s] after the first joint command and plant state (or start_time) before the window opens: the
plant's first seconds of catching up with its 1 kHz grid are not the steady state."""
PROGRAM_SPAN = 10.0
"""[s] of the paper's program: longer runs slow the path down so that it stays the paper's 1 m."""
COMMAND = "ipk/joint_command"
PLANT_STATE = "joint_states"
STAGE_TOPICS = ("fps/target", "cmt/target")


@dataclass(frozen=True)
class GraphConfig:
    """What to run: input rate, window, layout, executor; optional recorder and stage probes."""

    rate: float
    """[Hz] of nav/pose, gyro/imu and fps/target (truth stays at the shipped 100 Hz)."""
    duration: float
    """[s] measurement window."""
    layout: str = "processes"
    executor: str = "single"
    record: Path | None = None
    stages: bool = False

    @property
    def label(self) -> str:
        return f"{self.layout}/{self.executor} {self.rate:g} Hz"


@dataclass
class GraphResult:
    """Latency, counts and CPU of one run (see the module text)."""

    config: GraphConfig
    latency: Stats
    expected: int
    received: int
    lost: int
    late: int
    late_one_period: int
    plant_received: float
    cpu: dict[str, float]
    exit_codes: dict[str, int]
    stages: dict[str, Stats] = field(default_factory=dict)
    bag_bytes: int = 0

    @property
    def bad_fraction(self) -> float:
        """(lost + late) / expected."""
        return (self.lost + self.late) / max(1, self.expected)

    @property
    def cpu_total(self) -> float:
        """Cores used by the graph's processes (probe excluded)."""
        return sum(v for k, v in self.cpu.items() if k != "probe")

    @property
    def clean_exit(self) -> bool:
        return not any(self.exit_codes.values())

    @classmethod
    def failed(cls, config: GraphConfig, why: str) -> GraphResult:
        """A run that produced nothing: every target lost."""
        expected = round(config.duration * config.rate)
        nan = stats(np.array([]))
        return cls(config, nan, expected, 0, expected, 0, 0, float("nan"), {}, {"error: " + why: 1})

    def line(self) -> str:
        return (
            f"{self.config.label:30s} latency {self.latency.ms()}, lost {self.lost}, late {self.late} "
            f"(>1 period: {self.late_one_period}) of {self.expected} = {self.bad_fraction:.3%}, "
            f"plant got {self.plant_received:.2%}, CPU {self.cpu_total:.2f} cores"
        )


def write_params(path: Path, rate: float, start_time: float, span: float, namespace: str) -> Path:
    """``config/paper_graph.yaml`` with the input rates, a shared start_time, a path speed for ``span`` s.

    Node sections are keyed by the nodes' full names under ``namespace``
    (a plain ``cmt:`` key only reaches a ``/cmt`` node).
    """
    params = yaml.safe_load((REPO / "config" / "paper_graph.yaml").read_text())
    nav = params["nav_gyro_sim"]["ros__parameters"]
    nav.update(nav_rate=rate, gyro_rate=rate, start_time=start_time)
    fps = params["fps"]["ros__parameters"]
    fps.update(rate=rate, start_time=start_time, speed=fps["speed"] * PROGRAM_SPAN / max(PROGRAM_SPAN, span))
    keyed = keyed_under(params, namespace)
    path.write_text(yaml.safe_dump(keyed, sort_keys=False))
    return path


def _watch(stream: IO[bytes], seen: dict[str, float]) -> None:
    for raw in stream:
        line = raw.decode(errors="replace").strip()
        if line.startswith("first "):
            seen[line[len("first ") :]] = time.time()


def _sleep_until(t: float) -> None:
    time.sleep(max(0.0, t - time.time()))


def _start_graph(
    config: GraphConfig, params: Path, namespace: str, env: dict[str, str], log_dir: Path
) -> list[Proc]:
    procs = []
    groups, composed_options = layout_groups(config.layout)
    for group in groups:
        single = len(group) == 1
        composed = [str(executable("composed")), *group, *composed_options]
        command = [str(executable(group[0]))] if single else composed
        command += ["--ros-args", "--params-file", str(params), "-r", f"__ns:={namespace}"]
        procs.append(start("+".join(group), command, env, log_dir))
    if config.record is not None:
        command = [str(executable("recorder")), "--ros-args", "-p", f"output:={config.record}"]
        procs.append(start("recorder", [*command, "-r", f"__ns:={namespace}"], env, log_dir))
    return procs


def try_run_graph(config: GraphConfig, log_dir: Path) -> GraphResult:
    """:func:`run_graph`, with a run that fails to start reported as :meth:`GraphResult.failed`."""
    try:
        return run_graph(config, log_dir)
    except (RuntimeError, OSError) as exc:
        print(f"{config.label}: {exc}", flush=True)
        return GraphResult.failed(config, str(exc))


def run_graph(config: GraphConfig, log_dir: Path) -> GraphResult:
    """Launch, wait for the first joint command, measure over the window, stop; raise if nothing arrives."""
    log_dir.mkdir(parents=True, exist_ok=True)
    launch = time.time()
    start_time = launch + SETTLE
    span = SETTLE + WARMUP + config.duration + 2.0
    ns = namespace()
    params = write_params(log_dir / "params.yaml", config.rate, start_time, span, ns)
    env = ros_env(domain_id(), UVM_EXECUTOR=config.executor)
    out = log_dir / "probe.npz"
    topics = [f"{COMMAND}:JointState", f"{PLANT_STATE}:JointState"]
    topics += [f"{t}:PoseStamped" for t in STAGE_TOPICS] if config.stages else []
    probe = start(
        "probe",
        [PYTHON, "bench/probe.py", "--namespace", ns, "listen", *topics, "--plant-status", "--out", str(out)],
        env,
        log_dir,
        stdout_pipe=True,
    )
    seen: dict[str, float] = {}
    assert probe.process.stdout is not None
    threading.Thread(target=_watch, args=(probe.process.stdout, seen), daemon=True).start()
    graph = _start_graph(config, params, ns, env, log_dir)
    procs = [*graph, probe]
    try:
        deadline = time.time() + 40.0
        while not (COMMAND in seen and PLANT_STATE in seen) and time.time() < deadline:
            if any(p.process.poll() is not None for p in procs):
                raise RuntimeError(f"{config.label}: a process exited early; logs in {log_dir}")
            time.sleep(0.05)
        if not (COMMAND in seen and PLANT_STATE in seen):
            raise RuntimeError(f"{config.label}: no {COMMAND} or {PLANT_STATE} in 40 s; logs in {log_dir}")
        w0 = max(start_time, seen[COMMAND], seen[PLANT_STATE]) + WARMUP
        w1 = w0 + config.duration
        _sleep_until(w0)
        cpu0 = {p.name: cpu_seconds(p.pid) for p in procs}
        _sleep_until(w1)
        cpu1 = {p.name: cpu_seconds(p.pid) for p in procs}
        cpu = {name: (cpu1[name] - cpu0[name]) / config.duration for name in cpu0}
        _sleep_until(w1 + 0.5)
    finally:
        recorder = [p for p in graph if p.name == "recorder"]
        codes = stop([probe])
        codes.update(stop([p for p in graph if p.name != "recorder"]))
        codes.update(stop(recorder))  # last, so that it saw everything
    return _analyse(config, out, w0, w1, cpu, codes)


def _analyse(
    config: GraphConfig, out: Path, w0: float, w1: float, cpu: dict[str, float], codes: dict[str, int]
) -> GraphResult:
    period = 1.0 / config.rate
    stamps, arrivals = load_listen(out, COMMAND)
    inside = (stamps >= w0 * 1e9) & (stamps < w1 * 1e9)
    _, first = np.unique(stamps[inside], return_index=True)
    latency = ((arrivals[inside] - stamps[inside]) / 1e9)[first]
    expected = round((w1 - w0) * config.rate)
    received = len(latency)
    stage_stats = {}
    for topic in STAGE_TOPICS if config.stages else ():
        s, a = load_listen(out, topic)
        keep = (s >= w0 * 1e9) & (s < w1 * 1e9)
        stage_stats[topic] = stats((a[keep] - s[keep]) / 1e9)
    bag_bytes = 0
    if config.record is not None and config.record.exists():
        bag_bytes = sum(f.stat().st_size for f in config.record.rglob("*") if f.is_file())
    return GraphResult(
        config=config,
        latency=stats(latency),
        expected=expected,
        received=received,
        lost=max(0, expected - received),
        late=int(np.sum(latency > HOPS * period)),
        late_one_period=int(np.sum(latency > period)),
        plant_received=_plant_fraction(out, arrivals, w0, w1),
        cpu=cpu,
        exit_codes=codes,
        stages=stage_stats,
        bag_bytes=bag_bytes,
    )


def _plant_fraction(out: Path, arrivals: np.ndarray, w0: float, w1: float) -> float:
    """Commands the plant counted between its first and last status in the window / those the probe got."""
    status_stamps, counts = load_plant_status(out)
    inside = (status_stamps >= w0 * 1e9) & (status_stamps <= w1 * 1e9)
    if np.sum(inside) < 2:
        return float("nan")
    t, n = status_stamps[inside], counts[inside]
    probe = np.sum((arrivals > t[0]) & (arrivals <= t[-1]))
    return float((n[-1] - n[0]) / max(1, probe))
