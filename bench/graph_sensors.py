"""The paper's scenario through the node graph with realistic navigation: one row per sensor set.

Each run is ``graph_run.run_once`` (every node its own installed process, the program started by
the readiness handshake), corrected; the uncorrected run is sensor-independent and run once. Per run:
eps_max / eps_rms of the effector over [0, duration] (``report``'s rebuild from joint_states and truth)
and the error of cmt's corrected target against the exact correction with the true pose (what the
estimator costs, the arm's tracking aside).

    .venv/bin/python bench/graph_sensors.py [--seeds 1,2] [--duration 10] [--only dvl_ins,...]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from common import PYTHON, REPO, build, domain_id, ros_env

from uvm_correction.bags.bag_io import pose_series, read_bag
from uvm_correction.core.correction.transform import correct
from uvm_correction.core.rotation import matrix_from_quaternion, slerp
from uvm_correction.reporting.report import load_run

PARAMS = REPO / "config" / "paper_graph.yaml"
CASES: dict[str, tuple[str, dict[str, float]]] = {
    "paper": ("", {}),
    "paper + latency 0.05 s": ("", {"latency": 0.05}),
    "paper + latency 0.1 s": ("", {"latency": 0.1}),
    "dvl_ins": ("dvl_ins", {}),
    "paper_accuracy": ("paper_accuracy", {}),
    "usbl": ("usbl", {}),
}


def params_with(nav: dict[str, float], path: Path) -> Path:
    """config/paper_graph.yaml with nav_gyro_sim's values changed."""
    data = yaml.safe_load(PARAMS.read_text())
    data["nav_gyro_sim"]["ros__parameters"].update(nav)
    path.write_text(yaml.safe_dump(data))
    return path


def run(out: Path, params: Path, *, corrected: bool, sensors: str, seed: int, duration: float) -> Path:
    bag = out / "bag"
    script = (
        "from pathlib import Path; from uvm_correction.tools.graph_run import run_once; "
        f"run_once(corrected={corrected}, params_file=Path({str(params)!r}), bag_path=Path({str(bag)!r}), "
        f"duration={duration}, log_dir=Path({str(out / 'logs')!r}), sensors={sensors!r}, seed={seed})"
    )
    env = ros_env(domain_id())
    subprocess.run([PYTHON, "-c", script], env=env, check=True, cwd=out)
    return bag


def target_error(bag: Path) -> np.ndarray:
    """|cmt/target - R^T (P - Pc)| with the true pose, per cmt/target from t = 0 [m]."""
    s = read_bag(bag, ["/cmt/target", "/fps/target", "/truth/vehicle_pose", "/fps/program_start"])
    cn, cp, _ = pose_series(s["/cmt/target"])
    fn, fp, _ = pose_series(s["/fps/target"])
    tn, tp, tq = pose_series(s["/truth/vehicle_pose"])
    program_start: Any = s["/fps/program_start"].messages[-1]  # a std_msgs Header
    start = program_start.stamp
    t0 = start.sec * 1_000_000_000 + start.nanosec
    index = {int(n): i for i, n in enumerate(fn)}
    errors = []
    for i, stamp in enumerate(cn.tolist()):
        j = index.get(stamp)
        k = int(np.searchsorted(tn, stamp))
        if j is None or stamp < t0 or k == 0 or k >= len(tn):
            continue
        a = (stamp - tn[k - 1]) / (tn[k] - tn[k - 1])
        pc = tp[k - 1] * (1 - a) + tp[k] * a
        q = slerp(tq[k - 1], tq[k], a)
        errors.append(float(np.linalg.norm(cp[i] - correct(fp[j], pc, matrix_from_quaternion(q)))))
    return np.array(errors)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--only", default="", help="comma-separated case names (default: all)")
    parser.add_argument("--keep", type=Path, default=None, help="keep the runs' bags and logs here")
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    cases = {k: v for k, v in CASES.items() if not args.only or k in args.only.split(",")}
    build()
    print("| sensors | seed | corrected eps_max / eps_rms [mm] | cmt target error RMS (max) [mm] |")
    print("|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="uvm_graph_sensors_") as tmp:
        root = args.keep if args.keep is not None else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        for name, (preset, nav) in cases.items():
            for seed in seeds if (preset or nav) else seeds[:1]:
                out = root / f"{len(list(root.iterdir()))}"
                out.mkdir()
                params = params_with(nav, out / "params.yaml")
                bag = run(out, params, corrected=True, sensors=preset, seed=seed, duration=args.duration)
                row = load_run(bag, name, scenario_path=None).row(args.duration).point
                err = target_error(bag)
                print(
                    f"| {name} | {seed} | {row.maximum * 1e3:.3f} / {row.rms * 1e3:.3f} | "
                    f"{np.sqrt(np.mean(err**2)) * 1e3:.3f} ({err.max() * 1e3:.3f}) |",
                    flush=True,
                )
        out = root / "uncorrected"
        out.mkdir()
        bag = run(out, PARAMS, corrected=False, sensors="", seed=1, duration=args.duration)
        row = load_run(bag, "uncorrected", scenario_path=None).row(args.duration).point
        print(f"| uncorrected (any sensors) | - | {row.maximum * 1e3:.1f} / {row.rms * 1e3:.1f} | - |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
