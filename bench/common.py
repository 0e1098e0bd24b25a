"""Shared pieces of the ROS benchmarks: child environment, processes, CPU, statistics, output.

The benchmark scripts themselves never start rclpy; every process that does
(nodes, probes) is a child started with :func:`ros_env`, which keeps DDS on
this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, no static peers)
in a domain of its own (:func:`domain_id`) and under a namespace of its own
(:func:`namespace`). The nodes are the installed
executables of the colcon install in ``.colcon/install`` (``scripts/build_ws.sh``),
started as ``ros2 run`` starts them.
"""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uvm_correction.ros.local_dds import local_dds_env, use_local_dds
from uvm_correction.tools.graph_run import NodeProcess, start_process, stop_nodes

REPO = Path(__file__).resolve().parents[1]
BENCH = REPO / "bench"
PACKAGE = "uvm_correction"
INSTALL = Path(os.environ.get("UVM_COLCON_DIR", REPO / ".colcon")) / "install"
PREFIX = INSTALL / PACKAGE
PYTHON = sys.executable
CLK_TCK = os.sysconf("SC_CLK_TCK")
"""[ticks/s] unit of utime and stime in /proc/<pid>/stat."""

NAMESPACE_PREFIX = "/uvm_bench_"
_run_index = itertools.count()

# Belt and braces: nothing here starts rclpy, but any import of it would see these. The domain is
# each run's own (ros_env), so none is chosen here.
use_local_dds(pick_domain=False)


def domain_id() -> int:
    """A ROS domain id in 1..100 for the next run: from this process's pid, one further per run."""
    return 1 + (os.getpid() + next(_run_index)) % 100


def namespace() -> str:
    """A namespace of its own for the next run's topics and nodes.

    Domain ids are few and other work on this machine picks them the same way;
    a namespace keeps a run's topics apart from anyone sharing its domain.
    """
    return f"{NAMESPACE_PREFIX}{os.getpid()}_{next(_run_index)}"


def without_namespace(topic: str) -> str:
    """``/uvm_bench_<...>/a/b`` -> ``/a/b``; other names unchanged."""
    if topic.startswith(NAMESPACE_PREFIX):
        return "/" + topic.split("/", 2)[2]
    return topic


def ros_env(domain: int, **extra: str) -> dict[str, str]:
    """Environment of a child that starts rclpy: localhost-only DDS, ``domain``, the colcon install first."""
    env = local_dds_env(domain=domain)
    site = PREFIX / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(PREFIX), *filter(None, [env.get("AMENT_PREFIX_PATH")])])
    env["PYTHONPATH"] = os.pathsep.join([str(site), *filter(None, [env.get("PYTHONPATH")])])
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


def executable(name: str) -> Path:
    """``<install>/uvm_correction/lib/uvm_correction/<name>``; SystemExit with a hint if missing."""
    path = PREFIX / "lib" / PACKAGE / name
    if not os.access(path, os.X_OK):
        raise SystemExit(f"no executable {path}: build it with `bash scripts/build_ws.sh`")
    return path


@contextmanager
def log_root(prefix: str) -> Iterator[Path]:
    """A folder for a benchmark's logs and probe files: temporary, or kept under ``$UVM_BENCH_LOGS``."""
    keep = os.environ.get("UVM_BENCH_LOGS")
    if keep:
        path = Path(keep) / f"{prefix}{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}"
        path.mkdir(parents=True)
        yield path
        return
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        yield Path(tmp)


def build() -> None:
    """Build the colcon install (``scripts/build_ws.sh``), as ``scripts/demo.sh`` does before each run."""
    script = REPO / "scripts" / "build_ws.sh"
    subprocess.run(["bash", str(script)], check=True, cwd=REPO, stdout=subprocess.DEVNULL)


Proc = NodeProcess
"""A started child process and its log (``name``, ``process``, ``log_path``, ``pid``)."""


def start(
    name: str, command: list[str], env: dict[str, str], log_dir: Path, *, stdout_pipe: bool = False
) -> Proc:
    """:func:`~uvm_correction.tools.graph_run.start_process` in the repository's folder."""
    return start_process(name, command, log_dir, env=env, cwd=REPO, stdout_pipe=stdout_pipe)


def start_probe(
    name: str, ns: str, command: list[str], rate: float, duration: float, env: dict[str, str], log_dir: Path
) -> Proc:
    """``bench/probe.py --namespace <ns> <command> --rate <rate> --duration <duration>``, its stdout (the
    JSON report on its last line) piped."""
    probe = [PYTHON, "bench/probe.py", "--namespace", ns, *command, "--rate", str(rate)]
    return start(name, [*probe, "--duration", str(duration)], env, log_dir, stdout_pipe=True)


def stop(procs: list[Proc], timeout: float = 15.0) -> dict[str, int]:
    """:func:`~uvm_correction.tools.graph_run.stop_nodes` with the benchmarks' longer grace time."""
    return stop_nodes(procs, timeout)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time [s] of process ``pid`` so far (``/proc/<pid>/stat`` utime + stime);
    NaN once the process is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return float("nan")
    fields = text[text.rindex(")") + 2 :].split()  # after "pid (comm) ": fields start at 3 (state)
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


@dataclass(frozen=True)
class Stats:
    """Order statistics of a sample of latencies [s]."""

    n: int
    median: float
    p99: float
    max: float

    def ms(self) -> str:
        """``median / p99 / max`` in ms."""
        return f"{self.median * 1e3:.3f} / {self.p99 * 1e3:.3f} / {self.max * 1e3:.3f} ms"


def stats(values: np.ndarray) -> Stats:
    """Median, 99th percentile and maximum of ``values`` (NaN for an empty sample)."""
    if len(values) == 0:
        return Stats(0, float("nan"), float("nan"), float("nan"))
    v = np.asarray(values, dtype=float)
    return Stats(len(v), float(np.median(v)), float(np.percentile(v, 99)), float(np.max(v)))


def machine() -> dict[str, str]:
    """Architecture, core count and CPU model of this machine."""
    model = "unknown"
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("model name"):
            model = line.split(":", 1)[1].strip()
            break
    return {"arch": os.uname().machine, "nproc": str(os.cpu_count()), "cpu": model}


def write_json(path: Path | None, result: Any) -> None:
    """Write ``result`` (dataclasses allowed) to ``path`` as JSON, if a path is given."""
    if path is None:
        return

    def default(obj: Any) -> Any:
        if hasattr(obj, "__dataclass_fields__"):
            return asdict(obj)
        if isinstance(obj, np.generic):
            return obj.item()
        if isinstance(obj, Path):
            return str(obj)
        raise TypeError(f"not serialisable: {type(obj)}")

    path.write_text(json.dumps(result, default=default, indent=1))


def load_stats(data: dict[str, Any]) -> Stats:
    """A :class:`Stats` back from its JSON form."""
    return Stats(int(data["n"]), float(data["median"]), float(data["p99"]), float(data["max"]))
