"""Run every benchmark and write ``bench/RESULTS.md``: targets, measured figures, machine and date.

Each benchmark runs as its own process (so each has its own ROS domain, see
:func:`common.domain_id`): latency (with its bare-hop baseline), sustained
rate and options, recorder, offline speed, per-call costs. The colcon install
is rebuilt first, as ``scripts/demo.sh`` does. Run from the repository root::

    .venv/bin/python bench/run_all.py            # about 10 minutes
    .venv/bin/python bench/run_all.py --quick    # about 2 minutes, shorter windows
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from common import BENCH, PYTHON, REPO, build, machine
from results_md import render

SCRIPTS = ("bench_latency.py", "bench_rate.py", "bench_recorder.py")
"""Benchmarks that write JSON (``--json``)."""
CALL_LINE = re.compile(r"^(?P<label>.+?)\s+(?P<value>[0-9.]+) us(?:\s+\(target <= (?P<target>[0-9.]+) us)?")
OFFLINE_LINE = re.compile(r"^(?P<label>.+?)\s+[0-9.]+ s in\s+[0-9.]+ s wall:\s+(?P<rate>[0-9.]+)x real time")


def run_json_bench(script: str, quick: bool, out: Path) -> dict[str, Any]:
    """Run ``bench/<script> --json`` (its output goes to the console); its JSON results."""
    command = [PYTHON, str(BENCH / script), "--json", str(out), *(["--quick"] if quick else [])]
    print(f"\n$ {' '.join(command[1:])}", flush=True)
    subprocess.run(command, check=True, cwd=REPO)
    result: dict[str, Any] = json.loads(out.read_text())
    return result


def run_text_bench(script: str) -> list[str]:
    """Run ``bench/<script>``, echo and return its output lines."""
    print(f"\n$ bench/{script}", flush=True)
    output = subprocess.run(
        [PYTHON, str(BENCH / script)], check=True, cwd=REPO, capture_output=True, text=True
    )
    print(output.stdout, end="", flush=True)
    return output.stdout.splitlines()


def parse_calls(lines: list[str]) -> list[dict[str, Any]]:
    """``bench_calls.py`` lines -> label, us and target (or None)."""
    rows = []
    for line in lines:
        match = CALL_LINE.match(line)
        if match:
            target = match["target"]
            rows.append(
                {
                    "label": match["label"].strip(),
                    "us": float(match["value"]),
                    "target": float(target) if target else None,
                }
            )
    return rows


def parse_offline(lines: list[str]) -> list[dict[str, Any]]:
    """``bench_offline.py`` lines -> label and x real time."""
    return [
        {"label": m["label"].strip(), "rate": float(m["rate"])}
        for m in (OFFLINE_LINE.match(line) for line in lines)
        if m
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="about 2 minutes instead of 10")
    parser.add_argument("--no-build", action="store_true", help="use .colcon/install as it is")
    parser.add_argument("--output", type=Path, default=BENCH / "RESULTS.md")
    args = parser.parse_args()
    started = time.time()
    load_before = os.getloadavg()
    if not args.no_build:
        build()
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="bench_all_") as tmp:
        for script in SCRIPTS:
            results[script.removesuffix(".py")] = run_json_bench(
                script, args.quick, Path(tmp) / f"{script}.json"
            )
    results["offline"] = parse_offline(run_text_bench("bench_offline.py"))
    results["calls"] = parse_calls(run_text_bench("bench_calls.py"))
    command = "  ".join([".venv/bin/python bench/run_all.py", *(["--quick"] if args.quick else [])])
    context = {
        "command": command.strip(),
        "machine": machine(),
        "date": time.strftime("%Y-%m-%d %H:%M %Z"),
        "load": (load_before, os.getloadavg()),
        "wall": time.time() - started,
        "quick": args.quick,
    }
    args.output.write_text(render(results, context))
    saved = {"results": results, "context": context}
    args.output.with_suffix(".json").write_text(json.dumps(saved, indent=1))
    print(f"\nwrote {args.output} in {context['wall']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
