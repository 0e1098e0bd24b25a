"""Run the paper's scenario through the node graph, one process per node.

Each node is started as ``ros2 run uvm_correction <executable>`` would start
it: the executable is looked up as ``<prefix>/lib/uvm_correction/<executable>``
of the package's ament prefix (a colcon install, see ``scripts/demo.sh``), with
``--ros-args --params-file`` and per-run overrides. One run with correction and
one without, each recorded to a new MCAP bag by the ``recorder`` node, then
the ``report`` of both.

No fixed sleep decides when the program starts: ``fps`` waits until every
node of the chain (recorder included) says ``ready: yes`` in its status (up,
matched, fresh data, the arm holding the path's first point), then sets the
program's t = 0 ``start_margin`` later and announces it on
``fps/program_start``; ``nav_gyro_sim`` takes its time origin from that
announcement (:mod:`uvm_correction.ros.readiness`). This launcher watches the
same statuses: it fails after ``--ready-timeout`` seconds with a message naming
the node that is not ready, and records until ``t0 + duration``. A replay
likewise starts only once the recorder and the live stages subscribe to the
replayed topics.

``--vehicle-bag BAG --pose-topic TOPIC`` (``--imu-topic``, ``--world-convention``,
``--body-convention``, ``--start``, as ``offline_sim`` has them; docs/recorded_dive.md): a dive
recorded on the user's own vehicle instead of the simulated one. Its navigation, the truth from
its smoothed poses and the scenario's program are written to one bag
(:mod:`uvm_correction.bags.dive_playback`) and replayed on sim time into live ``cmt``, ``ipk`` and
``arm_plant`` (``--playback-rate``), with and without correction; both runs are recorded and
reported, followed by the dive's excursion, spectrum, noise and binding limit. A bag that cannot
give the vehicle exits 2 with a message naming the bag, the topic and what is wrong.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from uvm_correction.paths import PACKAGE, config_file

if TYPE_CHECKING:
    from uvm_correction.ros.readiness import GraphWatch

PIPELINE = ("nav_gyro_sim", "fps", "cmt", "ipk", "arm_plant")
VISUALISATION = ("viz",)
"""The separate marker node, started after the pipeline with ``--viz-node`` only (arm_plant draws the
markers itself by default); nobody waits for it."""
MARKERS = "viz/markers"
"""Recorded whenever a node of the run draws (arm_plant with ``markers_rate`` > 0, or ``viz``)."""
WAITED_FOR = ("recorder", "nav_gyro_sim", "cmt", "ipk", "arm_plant")
"""The nodes fps waits for (their status says ready) before the program starts."""
PROGRAM_DURATION = 10.0
"""[s] the program's length by default (the paper's)."""
READY_TIMEOUT = 90.0
"""[s] default longest wait for the chain to be ready (a slow, loaded machine takes ~10 s)."""
HOLD_AFTER = 0.5
"""[s] recorded after the program's end."""


class GraphRunError(RuntimeError):
    """A node failed to start, died, or did not exit cleanly."""


def find_executable(executable: str, package: str = PACKAGE) -> Path:
    """``<prefix>/lib/<package>/<executable>``, found as ``ros2 run`` finds it."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise GraphRunError(
            f"package {package!r} is not in AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r}: "
            "build it with colcon and source install/setup.sh (scripts/demo.sh does both)"
        ) from None
    path = prefix / "lib" / package / executable
    if not os.access(path, os.X_OK):
        raise GraphRunError(f"no executable {path}")
    return path


@dataclass
class NodeProcess:
    """A started child process and its log (:func:`start_process`)."""

    name: str
    process: subprocess.Popen[bytes]
    log_path: Path

    @property
    def pid(self) -> int:
        return self.process.pid


NICENESS = -10
"""Scheduling priority of the nodes (nice value): above ordinary work, as a vehicle computer runs its
control chain, so that another busy process on the machine does not starve it."""


@functools.cache
def priority_prefix() -> tuple[str, ...]:
    """``nice -n NICENESS`` if this user may raise a priority (root or CAP_SYS_NICE), else nothing
    (said once on stderr: the nodes then compete with every other process on equal terms)."""
    nice = shutil.which("nice")
    if nice is None:
        print("graph_run: no 'nice' command: nodes run at normal priority", file=sys.stderr)
        return ()
    probe = subprocess.run([nice, "-n", str(NICENESS), "true"], capture_output=True, text=True)
    if probe.returncode != 0 or probe.stderr:
        print(
            f"graph_run: may not raise the nodes' priority to nice {NICENESS} ({probe.stderr.strip()}): "
            "they run at normal priority",
            file=sys.stderr,
        )
        return ()
    return (nice, "-n", str(NICENESS))


def start_node(
    executable: str,
    params_file: Path,
    overrides: dict[str, str],
    log_dir: Path,
    *,
    namespace: str = "",
    remaps: dict[str, str] | None = None,
) -> NodeProcess:
    """Start one node as its own process, logging to ``log_dir/<executable>.log``, at
    :data:`NICENESS` when this user may raise a priority (see :func:`priority_prefix`)."""
    command = [
        *priority_prefix(),
        str(find_executable(executable)),
        "--ros-args",
        "--params-file",
        str(params_file),
    ]
    for key, value in overrides.items():
        command += ["-p", f"{key}:={value}"]
    for name, target in (remaps or {}).items():
        command += ["-r", f"{name}:={target}"]
    if namespace:
        command += ["-r", f"__ns:={namespace}"]
    return start_process(executable, command, log_dir)


def start_process(
    name: str,
    command: Sequence[str],
    log_dir: Path,
    *,
    env: dict[str, str] | None = None,
    cwd: Path | None = None,
    stdout_pipe: bool = False,
) -> NodeProcess:
    """Start ``command`` in a session of its own; stderr (and stdout unless ``stdout_pipe``) go to
    ``log_dir/<name>.log``. ``env`` None: this process's environment."""
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f"{name}.log"
    with log_path.open("wb") as log:
        process = subprocess.Popen(
            list(command),
            env=env,
            cwd=cwd,
            stdout=subprocess.PIPE if stdout_pipe else log,
            stderr=log,
            start_new_session=True,
        )
    return NodeProcess(name, process, log_path)


STACKS_GRACE = 10.0
"""[s] longest wait for a process that missed its stop deadline to write its threads' stacks
(SIGUSR1, :func:`uvm_correction.ros.runtime.run_nodes`) before it is killed."""
STACKS_MARK = b"most recent call first"
"""What :mod:`faulthandler` writes in the header of every thread's stack."""


def stop_nodes(nodes: Sequence[NodeProcess], timeout: float = 10.0) -> dict[str, int]:
    """SIGINT every process and wait for all of them; the exit codes.

    A process still running ``timeout`` s after the SIGINT gets SIGUSR1 (the nodes then print
    every thread's stack to their log: where the shutdown hangs) and SIGKILL once the stacks are
    in the log (at most :data:`STACKS_GRACE` s later); its code is then ``-SIGKILL`` even if it
    ended meanwhile (an exit that late is a hang to a launcher)."""
    for node in nodes:
        if node.process.poll() is None:
            node.process.send_signal(signal.SIGINT)
    codes: dict[str, int] = {}
    deadline = time.monotonic() + timeout
    for node in nodes:
        try:
            codes[node.name] = node.process.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            _log_stacks(node)
            node.process.kill()
            node.process.wait()
            codes[node.name] = -signal.SIGKILL
    return codes


def _log_stacks(node: NodeProcess) -> None:
    """SIGUSR1 to ``node``; back when its log holds a stack written after it, or it has ended, or
    :data:`STACKS_GRACE` s have passed."""
    start = node.log_path.stat().st_size if node.log_path.exists() else 0
    node.process.send_signal(signal.SIGUSR1)
    give_up = time.monotonic() + STACKS_GRACE
    while time.monotonic() < give_up and node.process.poll() is None:
        with node.log_path.open("rb") as log:
            log.seek(start)
            if STACKS_MARK in log.read():
                return
        with contextlib.suppress(subprocess.TimeoutExpired):
            node.process.wait(0.05)


def exit_failures(codes: dict[str, int], timeout: float = 10.0) -> dict[str, str]:
    """The processes that did not exit with 0, each with what happened, for an error message."""
    failed: dict[str, str] = {}
    for name, code in codes.items():
        if code == -signal.SIGKILL:
            failed[name] = f"still running {timeout:g} s after SIGINT, killed (stacks in its log)"
        elif code != 0:
            failed[name] = f"exit code {code}"
    return failed


@dataclass(frozen=True)
class LaunchStep:
    """Start ``executable`` ``delay`` seconds after the previous step."""

    executable: str
    delay: float = 0.0


def _check_alive(nodes: Sequence[NodeProcess]) -> None:
    for node in nodes:
        if node.process.poll() is not None:
            raise GraphRunError(
                f"{node.name} exited early with code {node.process.returncode}; see {node.log_path}"
            )


def _not_started(watch: GraphWatch, waited_for: Sequence[str] = WAITED_FOR) -> str:
    """Why fps has not started the program: the nodes not ready and their reasons."""
    from uvm_correction.ros.readiness import NO_STATUS

    waiting = watch.not_ready(waited_for)
    if "fps" not in watch.values:
        waiting["fps"] = NO_STATUS
    return "program not started by fps; not ready: " + (
        "; ".join(f"{n} ({r})" for n, r in waiting.items()) or "none (fps has not decided yet)"
    )


def plant_draws(params_file: Path, overrides: dict[str, str]) -> bool:
    """Whether arm_plant publishes viz/markers: its ``markers_rate`` (override, else the params file's
    ``arm_plant`` section, else the node's default 10 Hz) is above 0."""
    from uvm_correction.params_file import ParamsFileError, load_params_file, node_values

    rate = overrides.get("markers_rate")
    if rate is None:
        try:
            rate = node_values(load_params_file(params_file), "arm_plant").get("markers_rate")
        except ParamsFileError:
            return True  # the node reports the file's problem itself
    try:
        return rate is None or float(rate) > 0.0
    except (TypeError, ValueError):
        return True  # refused by the node with a message naming it


def run_once(
    *,
    corrected: bool,
    params_file: Path,
    bag_path: Path,
    duration: float,
    log_dir: Path,
    ready_timeout: float = READY_TIMEOUT,
    plan: Sequence[LaunchStep] | None = None,
    sensors: str = "",
    seed: int | None = None,
    waited_for: Sequence[str] = WAITED_FOR,
    foreign: Sequence[tuple[str, Sequence[str]]] = (),
    topics: Sequence[str] | None = None,
    remaps: dict[str, dict[str, str]] | None = None,
    viz_node: bool = False,
) -> dict[str, int]:
    """One recorded run of the whole graph; returns every node's exit code.

    ``sensors`` names a sensor preset (``config/sensors``) for nav_gyro_sim and cmt; ``seed``
    the measurement noise's seed. ``waited_for`` are the nodes fps waits for; ``foreign``
    (name, command) processes of the user's stack (a controller, say) started after the plan's
    nodes and stopped with them; ``topics`` the recorded topics (default: the pipeline's);
    ``remaps`` per executable, ``{name: target}``, given as ``-r name:=target``.

    ``plan`` (default: recorder, then the pipeline at once, and ``viz`` with ``viz_node``) sets the
    start order and delays; the program starts only when fps sees the chain ready, whatever
    the order. ``viz_node`` turns the plant's markers off (``markers_rate`` 0): ``viz`` draws them."""
    from uvm_correction.nodes.recorder import PIPELINE_TOPICS
    from uvm_correction.ros.readiness import GraphWatch

    if bag_path.exists():
        raise GraphRunError(f"bag {bag_path} exists already; choose another output folder")
    extra = VISUALISATION if viz_node else ()
    steps = list(plan) if plan is not None else [LaunchStep(e) for e in ("recorder", *PIPELINE, *extra)]
    overrides: dict[str, dict[str, str]] = {
        "fps": {"wait_for": "[" + ", ".join(waited_for) + "]", "ready_timeout": f"{ready_timeout:g}"},
        "nav_gyro_sim": {"follow_program_start": "true"},
        "cmt": {"correction_enabled": "true" if corrected else "false"},
        "arm_plant": {"markers_rate": "0.0"} if viz_node else {},
    }
    started = {s.executable for s in steps}
    drawing = "viz" in started or (
        "arm_plant" in started and plant_draws(params_file, overrides["arm_plant"])
    )
    recorded = (list(PIPELINE_TOPICS) if topics is None else list(topics)) + ([MARKERS] if drawing else [])
    overrides["recorder"] = {"output": str(bag_path), "topics": "[" + ", ".join(recorded) + "]"}
    if sensors:
        overrides["nav_gyro_sim"]["sensor_preset"] = sensors
        overrides["cmt"]["sensor_preset"] = sensors
    if seed is not None:
        overrides["nav_gyro_sim"]["seed"] = str(seed)
    watch = GraphWatch()
    nodes: list[NodeProcess] = []
    try:
        launched = time.monotonic()
        for step in steps:
            if step.delay > 0.0:
                watch.spin_for(step.delay)
            nodes.append(
                start_node(
                    step.executable,
                    params_file,
                    overrides.get(step.executable, {}),
                    log_dir,
                    remaps=(remaps or {}).get(step.executable),
                )
            )
        for name, command in foreign:
            nodes.append(start_process(name, command, log_dir))
        try:
            watch.wait(
                lambda: watch.program_start_ns is not None,
                ready_timeout,
                lambda: _not_started(watch, waited_for),
                lambda: _check_alive(nodes),
            )
        except TimeoutError as error:
            raise GraphRunError(str(error)) from None
        assert watch.program_start_ns is not None
        start = watch.program_start_ns / 1e9
        print(
            f"  chain ready after {time.monotonic() - launched:.1f} s; program t = 0 at {start:.3f}",
            flush=True,
        )
        end = start + duration + HOLD_AFTER
        while time.time() < end:
            _check_alive(nodes)
            watch.spin_for(min(0.1, max(0.0, end - time.time())))
    finally:
        watch.close()
        # The recorder goes last so that it sees every message the others sent.
        recorder = [n for n in nodes if n.name == "recorder"]
        codes = stop_nodes([n for n in nodes if n.name != "recorder"])
        codes.update(stop_nodes(recorder))
    failed = exit_failures(codes)
    if failed:
        raise GraphRunError(f"nodes did not exit cleanly: {failed}; logs in {log_dir}")
    add_transforms(bag_path, params_file)
    return codes


def add_transforms(bag_path: Path, params_file: Path) -> None:
    """``bag_viz``: /tf, /tf_static and /robot_description into the bag, for Foxglove's 3D panel
    (a bag that cannot take them is said so on stderr and left as recorded)."""
    from uvm_correction.bags.bag_viz import BagVizError, add_visualisation, arm_frames

    try:
        add_visualisation(bag_path, arm_frames(params_file))
    except (BagVizError, OSError, ValueError) as error:
        print(f"graph_run: bag_viz {bag_path}: {error}; the bag stays without /tf", file=sys.stderr)


REPLAYED_TOPICS = (
    "/nav/pose",
    "/gyro/imu",
    "/fps/target",
    "/truth/vehicle_pose",
    "/truth/imu",
    "/fps/program_start",
)
"""The sensor, program and ground-truth streams a replay feeds to live CMT, IPK and plant."""
LIVE_STAGES = ("cmt", "ipk", "arm_plant")
REPLAY_SUBSCRIBERS = ("recorder", "cmt", "arm_plant")
"""The nodes that subscribe to replayed topics: the replay starts once each of them does."""


def _wait_for_recorder(
    watch: GraphWatch, nodes: Sequence[NodeProcess], timeout: float, topics: Sequence[str] = REPLAYED_TOPICS
) -> None:
    """Until the recorder and the live stages spin and the recorder subscribes to every topic of the live
    stages (the replayed ``topics`` come later: their publisher is the replay)."""
    replayed = {t.strip("/") for t in topics}

    def pending() -> list[str]:
        missing = [f"{n} not spinning" for n in watch.not_spinning(("recorder", *LIVE_STAGES))]
        values = watch.values.get("recorder", {})
        waiting = {t.strip().strip("/") for t in values.get("waiting for", "").split(",") if t.strip()}
        return missing + [f"recorder not subscribed to {t}" for t in sorted(waiting - replayed)]

    try:
        watch.wait(lambda: not pending(), timeout, lambda: ", ".join(pending()), lambda: _check_alive(nodes))
    except TimeoutError as error:
        raise GraphRunError(str(error)) from None


def replay_once(
    *,
    source_bag: Path,
    params_file: Path,
    bag_path: Path,
    log_dir: Path,
    ready_timeout: float = READY_TIMEOUT,
    topics: Sequence[str] = REPLAYED_TOPICS,
    corrected: bool | None = None,
    rate: float = 1.0,
) -> dict[str, int]:
    """Replay a recorded run's inputs into live CMT, IPK and plant nodes on sim time; record the result.

    ``topics``: the played topics (a recorded dive's, :mod:`uvm_correction.bags.dive_playback`: then the
    recorder records them beside the pipeline's outputs); ``corrected``: cmt's ``correction_enabled``
    (None: the params file's); ``rate``: the playback's speed (sim time runs at this rate of the wall
    clock: below 1 every node has more wall time per simulated second)."""
    from uvm_correction.nodes.recorder import PIPELINE_TOPICS
    from uvm_correction.ros.readiness import GraphWatch

    if bag_path.exists():
        raise GraphRunError(f"bag {bag_path} exists already; choose another output folder")
    sim_time = {"use_sim_time": "true"}
    recording = {"output": str(bag_path), **sim_time}
    if tuple(topics) != REPLAYED_TOPICS:
        inputs = {t.strip("/") for t in REPLAYED_TOPICS}
        outputs = [t for t in PIPELINE_TOPICS if t not in inputs]
        drawn = [MARKERS] if plant_draws(params_file, {}) else []
        recording["topics"] = "[" + ", ".join([*outputs, *(t.strip("/") for t in topics), *drawn]) + "]"
    stage_overrides: dict[str, dict[str, str]] = {stage: dict(sim_time) for stage in LIVE_STAGES}
    if corrected is not None:
        stage_overrides["cmt"]["correction_enabled"] = "true" if corrected else "false"
    watch = GraphWatch()
    nodes = [start_node("recorder", params_file, recording, log_dir)]
    replay: NodeProcess | None = None
    try:
        nodes += [start_node(stage, params_file, stage_overrides[stage], log_dir) for stage in LIVE_STAGES]
        _wait_for_recorder(watch, nodes, ready_timeout, topics)
        played = "[" + ", ".join(topics) + "]"
        subscribers = "[" + ", ".join(REPLAY_SUBSCRIBERS) + "]"
        replay = start_node(
            "replay",
            params_file,
            {
                "bag": str(source_bag),
                "topics": played,
                "rate": f"{rate:g}",
                "clock_frequency": "500.0",
                "wait_for": subscribers,
                "wait_timeout": f"{ready_timeout:g}",
            },
            log_dir,
        )
        code = replay.process.wait()
        if code != 0:
            raise GraphRunError(f"replay exited with code {code}; see {replay.log_path}")
        _check_alive(nodes)
    finally:
        watch.close()
        codes = stop_nodes(nodes[1:] + ([replay] if replay is not None else []))
        codes.update(stop_nodes(nodes[:1]))
    failed = exit_failures(codes)
    if failed:
        raise GraphRunError(f"nodes did not exit cleanly: {failed}; logs in {log_dir}")
    return codes


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="graph_run", description=__doc__.splitlines()[0])
    parser.add_argument("--params-file", type=Path, default=config_file("paper_graph.yaml"))
    parser.add_argument("--output", type=Path, default=Path("results/graph"), help="bags, logs and plots")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help=f"program length [s] (default {PROGRAM_DURATION:g}; a recorded dive: its scenario's)",
    )
    parser.add_argument("--scenario", default=None, help="scenario YAML for the report's path curve")
    parser.add_argument(
        "--sensors",
        default="",
        help="sensor preset of nav_gyro_sim and cmt (config/sensors: paper, dvl_ins, paper_accuracy, usbl)",
    )
    parser.add_argument("--seed", type=int, default=None, help="seed of the measurement noise")
    parser.add_argument(
        "--viz-node",
        action="store_true",
        help="draw viz/markers with the separate viz node (as for an arm without this plant) instead of "
        "arm_plant (its markers_rate set to 0)",
    )
    parser.add_argument(
        "--ready-timeout",
        type=float,
        default=READY_TIMEOUT,
        help="[s] longest wait for every node to be ready before the program starts",
    )
    parser.add_argument(
        "--replay",
        type=Path,
        default=None,
        help="instead of simulating: replay this bag's sensor, program and truth streams into live cmt, ipk "
        "and arm_plant (sim time), record, and report against the original",
    )
    dive = parser.add_argument_group(
        "a recorded dive (docs/recorded_dive.md): the vehicle of a bag of your own, played into live cmt, "
        "ipk and arm_plant on sim time, with and without correction"
    )
    dive.add_argument(
        "--vehicle-bag", type=Path, default=None, help="rosbag2 folder (sqlite3, MCAP) or ROS 1 .bag"
    )
    dive.add_argument("--pose-topic", default=None, help="nav_msgs/Odometry, or PoseStamped with --imu-topic")
    dive.add_argument(
        "--imu-topic", default=None, help="sensor_msgs/Imu for the attitude (default: the pose's)"
    )
    dive.add_argument("--world-convention", choices=("enu", "ned"), default=None, help="enu (default) or ned")
    dive.add_argument("--body-convention", choices=("flu", "frd"), default=None, help="flu (default) or frd")
    dive.add_argument(
        "--start",
        type=float,
        default=None,
        help="[s] the program's t = 0 after the bag's first message (default 6)",
    )
    dive.add_argument(
        "--playback-rate",
        type=float,
        default=1.0,
        help="speed of the dive's playback (sim time): below 1 gives every node more wall time per simulated "
        "second (a loaded machine)",
    )
    dive.add_argument(
        "--tolerance", type=float, default=0.001, help="[m] eps_max the arm must hold for no limit to bind"
    )
    return parser.parse_args(argv)


def dive_main(args: argparse.Namespace, out: Path) -> int:
    """``--vehicle-bag BAG``: the recorded dive played through live cmt, ipk and arm_plant with and
    without correction, both recorded, then the report and the dive's lines (excursion, spectrum, noise,
    binding limit)."""
    from uvm_correction.bags.dive_playback import playback_params, write_playback_bag
    from uvm_correction.core.runners.scenario import ScenarioError, load_scenario
    from uvm_correction.reporting.dive import dive_lines, motion_spectrum
    from uvm_correction.reporting.plots import plot_vehicle_spectrum
    from uvm_correction.tools.offline_sim import binding_line, scenario_with_bag

    if not 1e-3 <= args.playback_rate <= 1000.0:  # replay's own bounds of its rate
        print(
            f"graph_run: --playback-rate must be in [0.001, 1000], got {args.playback_rate}", file=sys.stderr
        )
        return 2
    try:
        scenario = scenario_with_bag(load_scenario(args.scenario), args)
        assert scenario.vehicle_bag is not None and scenario.recording is not None
        playback = write_playback_bag(scenario, out / "dive_input")
        spec = scenario.vehicle_bag
        params = playback_params(
            args.params_file,
            playback,
            (spec.world_convention, spec.body_convention),
            out / "dive_params.yaml",
        )
    except ScenarioError as error:
        print(f"graph_run: {error}", file=sys.stderr)
        return 2
    copied = ", ".join(f"{topic} {n}" for topic, n in playback.navigation.items())
    print(
        f"recorded dive {spec.bag} -> {playback.bag} (navigation copied: {copied}; cmt vehicle_input "
        f"{playback.vehicle_input}, frames {playback.world_frame} / {playback.body_frame}) -> {params}",
        flush=True,
    )
    bags = {"corrected": out / "dive_corrected", "uncorrected": out / "dive_uncorrected"}
    try:
        for label, bag in bags.items():
            print(
                f"playing the dive {label} ({scenario.duration:g} s program, playback rate "
                f"{args.playback_rate:g}) -> {bag}",
                flush=True,
            )
            replay_once(
                source_bag=playback.bag,
                params_file=params,
                bag_path=bag,
                log_dir=out / "logs" / label,
                ready_timeout=args.ready_timeout,
                topics=playback.topics,
                corrected=label == "corrected",
                rate=args.playback_rate,
            )
    except GraphRunError as error:
        print(f"graph_run: {error}", file=sys.stderr)
        return 1
    report = [str(find_executable("report"))]
    for label, bag in bags.items():
        report += [f"--{label}", str(bag)]
    report += [
        "--output",
        str(out / "plots"),
        "--duration",
        f"{scenario.duration:g}",
        "--params-file",
        str(params),
    ]
    if args.scenario:
        report += ["--scenario", args.scenario]
    code = subprocess.call(report)
    lines = dive_lines(scenario.recording, (0.0, scenario.duration))
    try:
        lines.append(binding_line(scenario, args.tolerance))
    except ScenarioError as error:
        print(f"graph_run: {error}", file=sys.stderr)
        return 2
    print("\n" + "\n".join(lines))
    spectrum = motion_spectrum(scenario.recording, (0.0, scenario.duration))
    plot = plot_vehicle_spectrum(
        spectrum.frequency,
        spectrum.position,
        spectrum.attitude,
        out / "plots" / "vehicle_spectrum.png",
        title="The recorded vehicle's motion: where its energy is",
    )
    print(f"plots: {plot}\nbags: {bags['corrected']} {bags['uncorrected']}\nlogs: {out / 'logs'}")
    return code


def replay_main(args: argparse.Namespace, out: Path) -> int:
    """``--replay BAG``: the recorded inputs through live correction, IK and plant, then both reports."""
    assert args.replay is not None
    bag = out / "replayed"
    print(f"replaying {args.replay} into live {', '.join(LIVE_STAGES)} -> {bag}", flush=True)
    try:
        replay_once(
            source_bag=args.replay,
            params_file=args.params_file,
            bag_path=bag,
            log_dir=out / "logs",
            ready_timeout=args.ready_timeout,
        )
    except GraphRunError as error:
        print(f"graph_run: {error}", file=sys.stderr)
        return 1
    code = 0
    for label, path in (("recorded", args.replay), ("replayed", bag)):
        print(f"\n{label}: {path}", flush=True)
        command = [str(find_executable("report")), "--corrected", str(path), "--duration", str(args.duration)]
        if label == "recorded":
            command += ["--no-plots"]
        else:  # the arm the replayed run used: the params file's
            command += ["--output", str(out / "plots"), "--params-file", str(args.params_file)]
        code = code or subprocess.call(command)
    return code


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = args.output / stamp
    if args.vehicle_bag is not None:
        return dive_main(args, out)
    if args.duration is None:
        args.duration = PROGRAM_DURATION
    if args.replay is not None:
        return replay_main(args, out)
    bags = {"corrected": out / "paper_corrected", "uncorrected": out / "paper_uncorrected"}
    try:
        for label, bag in bags.items():
            print(f"running the graph {label} ({args.duration:.0f} s program) -> {bag}", flush=True)
            run_once(
                corrected=label == "corrected",
                params_file=args.params_file,
                bag_path=bag,
                duration=args.duration,
                log_dir=out / "logs" / label,
                ready_timeout=args.ready_timeout,
                sensors=args.sensors,
                seed=args.seed,
                viz_node=args.viz_node,
            )
    except GraphRunError as error:
        print(f"graph_run: {error}", file=sys.stderr)
        return 1
    report = [
        str(find_executable("report")),
        "--corrected",
        str(bags["corrected"]),
        "--uncorrected",
        str(bags["uncorrected"]),
        "--output",
        str(out / "plots"),
        "--duration",
        str(args.duration),
        "--params-file",
        str(args.params_file),
    ]
    if args.scenario:
        report += ["--scenario", args.scenario]
    code = subprocess.call(report)
    print(f"bags: {bags['corrected']} {bags['uncorrected']}\nlogs: {out / 'logs'}")
    return code


if __name__ == "__main__":
    sys.exit(main())
