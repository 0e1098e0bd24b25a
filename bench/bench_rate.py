"""Sustained input rate of the node graph, CPU per node, and the executor and composition options.

1. Ladder: the graph of separate processes (shipped layout, events
   executor, the nodes' default) is screened at rising input rates (short runs); the highest
   rate that keeps up is then run for the full window (60 s). "Keeps up":
   fewer than 0.1 % of the expected fps targets lost or late at the probe on
   ``ipk/joint_command`` (definitions in :mod:`graph`).
2. CPU per node at 500 Hz, from ``/proc/<pid>/stat`` (utime + stime over the
   window), as a fraction of one core and in CPU-microseconds per input sample.
3. Options at 100 Hz, 500 Hz and 1 kHz: the SingleThreadedExecutor
   (``UVM_EXECUTOR=single``) and the ``composed`` executable holding several
   nodes in one process (layouts in :data:`graph.LAYOUTS`), with its
   in-process topics and, as ``-dds``, without; the one that keeps up in
   screening at the highest rate (the fewest bad targets, then the least
   CPU) is run for the full window at that rate too.

Run from the repository root (after ``bash scripts/build_ws.sh``)::

    .venv/bin/python bench/bench_rate.py [--quick]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench_latency import run_json
from common import log_root, write_json
from graph import GraphConfig, GraphResult, try_run_graph

TARGET_RATE = 1000.0
"""[Hz]"""
BAD_LIMIT = 1e-3
"""Largest fraction of targets lost or late that still counts as keeping up."""
LADDER = (100.0, 200.0, 500.0, 1000.0, 1500.0, 2000.0)
QUICK_LADDER = (500.0, 1000.0)
CPU_RATE = 500.0
OPTION_RATES = (100.0, CPU_RATE, TARGET_RATE)
"""[Hz] the shipped rate, the CPU figure's and the target."""
VARIANTS = (
    ("processes", "single"),
    ("composed2", "events"),
    ("composed3", "events"),
    ("composed4", "events"),
    ("composed5", "events"),
    ("composed5-dds", "events"),
    ("composed5", "single"),
)
QUICK_VARIANTS = (("processes", "single"), ("composed4", "events"), ("composed5", "events"))


def keeps_up(result: GraphResult) -> bool:
    return result.bad_fraction < BAD_LIMIT and result.clean_exit


class Runner:
    """Runs graph configurations into numbered log folders and prints each result."""

    def __init__(self, log_root: Path) -> None:
        self.log_root = log_root
        self.count = 0
        self.results: list[GraphResult] = []

    def __call__(self, config: GraphConfig, kind: str) -> GraphResult:
        self.count += 1
        result = try_run_graph(config, self.log_root / f"{self.count:02d}")
        self.results.append(result)
        print(f"[{kind}] {result.line()} -> {'keeps up' if keeps_up(result) else 'falls behind'}", flush=True)
        return result


def ladder(run: Runner, rates: tuple[float, ...], screen: float, layout: str, executor: str) -> float:
    """Highest screened rate that keeps up (rates up to 500 Hz are always screened, for the CPU figure)."""
    best = 0.0
    for rate in rates:
        result = run(GraphConfig(rate, screen, layout, executor), "screen")
        if keeps_up(result):
            best = rate
        elif rate >= CPU_RATE:
            break
    return best


def confirm(
    run: Runner, rates: list[float], window: float, layout: str, executor: str
) -> tuple[float, GraphResult]:
    """Full-window runs from the highest candidate down (two at most); the first that keeps up."""
    result: GraphResult | None = None
    for rate in sorted(rates, reverse=True)[:2]:
        result = run(GraphConfig(rate, window, layout, executor), "confirm")
        if keeps_up(result):
            return rate, result
    assert result is not None
    return 0.0, result


def cpu_lines(result: GraphResult) -> list[str]:
    rate = result.config.rate
    return [
        f"  {name:36s} {share * 100:6.1f} % of a core, {share / rate * 1e6:7.1f} CPU-us per input sample"
        for name, share in result.cpu.items()
    ] + [f"  {'graph total':36s} {result.cpu_total * 100:6.1f} %"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short runs (about a minute)")
    parser.add_argument("--window", type=float, default=None, help="[s] confirmation run (60, quick 10)")
    parser.add_argument("--screen", type=float, default=None, help="[s] screening run (4, quick 3)")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    args = parser.parse_args()
    window = args.window or (10.0 if args.quick else 60.0)
    screen = args.screen or (3.0 if args.quick else 4.0)
    with log_root("bench_rate_") as tmp:
        run = Runner(tmp)
        rates = QUICK_LADDER if args.quick else LADDER
        best = ladder(run, rates, screen, "processes", "events")
        passed = [r.config.rate for r in run.results if keeps_up(r)]
        sustained, confirmed = confirm(run, passed or [rates[0]], window, "processes", "events")
        at_cpu = next(r for r in run.results if r.config.rate == CPU_RATE)
        print(f"sustained (processes/events, {window:g} s): {sustained:g} Hz (screening: {best:g} Hz)")
        print(f"CPU per node at {CPU_RATE:g} Hz ({at_cpu.config.label}):", *cpu_lines(at_cpu), sep="\n")
        options: list[GraphResult] = []
        for layout, executor in QUICK_VARIANTS if args.quick else VARIANTS:
            for rate in (CPU_RATE,) if args.quick else OPTION_RATES:
                options.append(run(GraphConfig(rate, screen, layout, executor), "option"))
        option_best = best_option(options)
        option_confirmed = None
        if option_best is not None:
            chosen = GraphConfig(
                option_best.config.rate, window, option_best.config.layout, option_best.config.executor
            )
            option_confirmed = run(chosen, "confirm")
    write_json(
        args.json,
        {
            "window": window,
            "screen": screen,
            "sustained": sustained,
            "screened_best": best,
            "confirmed": run_json(confirmed),
            "cpu_run": run_json(at_cpu),
            "runs": [run_json(r) for r in run.results],
            "option_confirmed": run_json(option_confirmed) if option_confirmed is not None else None,
        },
    )


def best_option(options: list[GraphResult]) -> GraphResult | None:
    """The option that kept up in screening at the highest rate, fewest bad targets, least CPU."""
    passed = [r for r in options if keeps_up(r)]
    return min(passed, key=lambda r: (-r.config.rate, r.bad_fraction, r.cpu_total), default=None)


if __name__ == "__main__":
    main()
