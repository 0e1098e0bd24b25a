"""Markdown of the benchmark results (``bench/RESULTS.md``), from the JSON the benchmarks write.

Kept apart from :mod:`run_all` so that the page can be re-rendered from the
saved ``RESULTS.json`` without running anything::

    .venv/bin/python bench/results_md.py bench/RESULTS.json > bench/RESULTS.md
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

HOPS = 3
MEDIAN_FACTOR = 2.0
P99_TARGET = 3e-3
BAD_LIMIT = 1e-3
RATE_TARGET = 1000.0
RECORDER_TARGET = 20_000.0
OFFLINE_TARGET = 50.0
REACHED = 0.99
"""A recorder step counts at its requested rate when the publisher reached this share of it."""

NONE = "-"
"""Cell of a row without a target."""
Row = tuple[str, str, str, str]


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:.2f} ms"


def percent(share: float) -> str:
    """``12.3%``, or NONE when not measured (NaN)."""
    return NONE if share != share else f"{share:.1%}"


def yes(flag: bool) -> str:
    return "yes" if flag else "no"


def keeps_up(run: dict[str, Any]) -> bool:
    return bool(run["bad_fraction"] < BAD_LIMIT and run["clean_exit"])


def label(run: dict[str, Any]) -> str:
    c = run["config"]
    return f"{c['layout']}/{c['executor']}"


def table(header: tuple[str, ...], rows: Sequence[tuple[str, ...]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def target_rows(results: dict[str, Any]) -> list[Row]:
    """The summary table: what, target, measured, met."""
    lat = results["bench_latency"]
    bare = lat["bare_hop_median"]
    budget = MEDIAN_FACTOR * HOPS * bare
    rows: list[Row] = []
    for run in lat["runs"]:
        m = run["latency"]
        rows.append(
            (
                f"latency fps stamp -> `ipk/joint_command`, median, {run['config']['rate']:g} Hz, "
                f"{label(run)}",
                f"<= 2 x 3 hops x {ms(bare)} = {ms(budget)}",
                f"{ms(m['median'])} ({m['median'] / bare:.1f} bare hops)",
                yes(m["median"] <= budget),
            )
        )
    for run in lat["runs"]:
        if run["config"]["rate"] == 500:
            p99 = run["latency"]["p99"]
            rows.append(
                (
                    f"latency p99, 500 Hz, {label(run)}",
                    "<= 3 ms",
                    f"{ms(p99)} ({p99 / bare:.1f} bare hops)",
                    yes(p99 <= P99_TARGET),
                )
            )
    got = ", ".join(
        f"{percent(r['plant_received'])} at {r['config']['rate']:g} Hz ({label(r)})" for r in lat["runs"]
    )
    rows.append(
        (
            "latency to the plant's receipt",
            NONE,
            f"not observable without a change to arm_plant; plant got {got}",
            NONE,
        )
    )
    rate = results["bench_rate"]
    confirmed = rate["confirmed"]
    rows.append(
        (
            f"sustained input rate, {rate['window']:g} s, {label(confirmed)}",
            f">= {RATE_TARGET:g} Hz with < 0.1 % late or lost",
            f"{rate['sustained']:g} Hz ({confirmed['bad_fraction']:.3%} late or lost at "
            f"{confirmed['config']['rate']:g} Hz; screening {rate['screened_best']:g} Hz)",
            yes(rate["sustained"] >= RATE_TARGET),
        )
    )
    option = rate["option_confirmed"]
    if option is None:
        rows.append(
            (
                "sustained input rate, best executor/composition option",
                f">= {RATE_TARGET:g} Hz",
                "no option kept up in screening",
                "no",
            )
        )
    else:
        rows.append(
            (
                f"sustained input rate, best option ({label(option)}), {rate['window']:g} s",
                f">= {RATE_TARGET:g} Hz with < 0.1 % late or lost",
                f"{option['config']['rate']:g} Hz: {option['bad_fraction']:.3%} late or lost"
                + ("" if keeps_up(option) else ", so not kept up"),
                yes(keeps_up(option) and option["config"]["rate"] >= RATE_TARGET),
            )
        )
    rec = results["bench_recorder"]
    for executor in rec["lossless"]:
        lossless = lossless_rate(rec["steps"], executor)
        rows.append(
            (
                f"recorder ({executor} executor), messages/s written without loss",
                f">= {RECORDER_TARGET:,.0f}/s",
                f"{lossless:,.0f}/s",
                yes(lossless >= RECORDER_TARGET),
            )
        )
    bag = rec["bag"]
    rows.append(
        (
            "bag size per minute, graph at 1 kHz input",
            NONE,
            f"{bag['per_minute_recorded'] / 1e6:.1f} MB as recorded; "
            f"{bag['per_minute_nominal'] / 1e6:.1f} MB at nominal rates",
            NONE,
        )
    )
    for item in results["offline"]:
        if item["label"].startswith("single run (best"):
            rows.append(
                (
                    "offline simulator, paper scenario",
                    f">= {OFFLINE_TARGET:g}x real time",
                    f"{item['rate']:.0f}x",
                    yes(item["rate"] >= OFFLINE_TARGET),
                )
            )
    for call in results["calls"]:
        if call["target"] is not None:
            rows.append(
                (
                    call["label"],
                    f"<= {call['target']:g} us",
                    f"{call['us']:.2f} us",
                    yes(call["us"] <= call["target"]),
                )
            )
    return rows


def lossless_rate(steps: list[dict[str, Any]], executor: str) -> float:
    """Highest step of ``executor`` with every message in the bag, at its requested rate if reached."""
    best = 0.0
    for s in steps:
        if s["executor"] == executor and s["sent"] == s["in_bag"] and s["recorder_exit"] == 0:
            best = max(best, s["rate"] if s["achieved"] >= REACHED * s["rate"] else s["achieved"])
    return best


def run_row(run: dict[str, Any], bare: float) -> tuple[str, ...]:
    c, m = run["config"], run["latency"]
    return (
        label(run),
        f"{c['rate']:g}",
        f"{c['duration']:g}",
        f"{m['median'] * 1e3:.2f} / {m['p99'] * 1e3:.2f} / {m['max'] * 1e3:.2f}",
        f"{m['median'] / bare:.1f} / {m['p99'] / bare:.1f} / {m['max'] / bare:.1f}",
        f"{run['received']}/{run['expected']}",
        str(run["lost"]),
        f"{run['late']} ({run['late_one_period']})",
        f"{run['bad_fraction']:.3%}",
        percent(run["plant_received"]),
        f"{run['cpu_total']:.2f}",
        yes(keeps_up(run)),
    )


RUN_HEADER = (
    "layout/executor",
    "rate [Hz]",
    "window [s]",
    "latency median / p99 / max [ms]",
    "the same [bare hop medians]",
    "received/expected",
    "lost",
    "late > 3 periods (> 1 period)",
    "late or lost",
    "plant got",
    "CPU [cores]",
    "keeps up",
)


def render(results: dict[str, Any], context: dict[str, Any]) -> str:
    """The whole page."""
    m = context["machine"]
    load = context["load"]
    lines = [
        "# Benchmark results",
        "",
        f"Regenerate with `{context['command']}` from the repository root"
        f"{' (quick mode: short windows)' if context['quick'] else ''}.",
        "",
        f"Machine: `{m['arch']}`, {m['nproc']} cores, {m['cpu']}. Date: {context['date']}. "
        f"Load average (1 min) before / after: {load[0][0]:.2f} / {load[1][0]:.2f}; "
        f"the suite took {context['wall']:.0f} s. Other work shares this machine; the load average "
        "shows how much (the graph figures depend on it).",
        "",
        "## Targets",
        "",
        *table(("what", "target", "measured", "met"), target_rows(results)),
        "",
        *details(results),
    ]
    return "\n".join(lines) + "\n"


DEFINITIONS = (
    "- Latency: arrival wall time at a probe subscribed to `ipk/joint_command` minus the command's",
    "  header stamp. The stamp is the fps target's, which CMT pairs with the nav/gyro state at that",
    "  same stamp: the age of the measurement a joint target was computed from. Three transport hops:",
    "  `fps/target`, `cmt/target`, `ipk/joint_command`.",
    "- Bare hop median: mean of the bare publisher -> subscriber medians of those three hops (same",
    "  types and QoS, two processes, nothing computed, 500 Hz).",
    "- Lost: expected targets (window x rate) minus distinct joint-command stamps received in the",
    "  window. Late: latency above one input period per hop (3 periods); in brackets above 1 period.",
    "- Plant got: commands counted by `arm_plant` (its status) over those the probe received",
    "  meanwhile. The plant publishes no per-command stamp, so its receipt latency is not measured.",
    "- Inputs: `nav/pose`, `gyro/imu` and `fps/target` at the rate; truth and plant outputs at the",
    "  shipped 100 Hz. CPU: utime + stime from `/proc/<pid>/stat` over the window, probe excluded.",
    "- Layouts: `processes` = one process per node (installed executables); `composed2` = `cmt` and",
    "  `ipk` in one `composed` process; `composed3` = `cmt`, `ipk` and `arm_plant` in one;",
    "  `composed4` = `nav_gyro_sim`, `fps`, `cmt` and `ipk` in one, the plant apart; `composed5` = all",
    "  five in one. A composed process delivers the topics between its nodes in-process (written to",
    "  DDS only for subscribers outside, here the probe's `ipk/joint_command`); `-dds` = the same",
    "  with `--no-intra-process`, every topic through DDS. Executor: `UVM_EXECUTOR=events`",
    "  (rclpy.experimental.EventsExecutor, the nodes' default) or `single` (SingleThreadedExecutor).",
    "- Keeps up: fewer than 0.1 % of the targets late or lost. Screening windows are short; the",
    "  sustained figure is a full-window run.",
)


def details(results: dict[str, Any]) -> list[str]:
    lat, rate, rec = results["bench_latency"], results["bench_rate"], results["bench_recorder"]
    hop_rows = [
        (
            h["topic"],
            h["type"],
            *(f"{h['latency'][k] * 1e3:.3f}" for k in ("median", "p99", "max")),
            f"{h['received']}/{h['sent']}",
        )
        for h in lat["hops"].values()
    ]
    cpu = rate["cpu_run"]
    cpu_rows = [
        (name, f"{share * 100:.1f}", f"{share / cpu['config']['rate'] * 1e6:.0f}")
        for name, share in cpu["cpu"].items()
    ]
    flood_rows = [
        (
            s["executor"],
            f"{s['rate']:,.0f}",
            f"{s['achieved']:,.0f}",
            f"{s['in_bag']}/{s['sent']}",
            str(s["sent"] - s["in_bag"]),
            f"{s['recorder_cpu']:.0%}",
        )
        for s in rec["steps"]
    ]
    bag = rec["bag"]
    return [
        "## Definitions",
        "",
        *DEFINITIONS,
        "",
        "## Bare hop (baseline, same run)",
        "",
        *table(("topic", "type", "median [ms]", "p99 [ms]", "max [ms]", "received/sent"), hop_rows),
        "",
        f"Bare hop median along the path: {lat['bare_hop_median'] * 1e3:.3f} ms.",
        "",
        "## Latency through the graph",
        "",
        *table(RUN_HEADER, [run_row(r, lat["bare_hop_median"]) for r in lat["runs"]]),
        "",
        "## Sustained rate: ladder, confirmation and options",
        "",
        *table(RUN_HEADER, [run_row(r, lat["bare_hop_median"]) for r in rate["runs"]]),
        "",
        f"## CPU per process at {cpu['config']['rate']:g} Hz ({label(cpu)})",
        "",
        *table(("process", "% of a core", "CPU-us per input sample"), cpu_rows),
        "",
        "## Recorder",
        "",
        *table(
            ("executor", "requested [msg/s]", "published [msg/s]", "in bag/sent", "lost", "recorder CPU"),
            flood_rows,
        ),
        "",
        f"Bag of the graph at 1 kHz input ({bag['span']:.1f} s recorded): "
        f"{bag['per_minute_recorded'] / 1e6:.1f} MB/min at the rates reached "
        f"({bag['messages_per_second']:.0f} msg/s, fps/target {bag['fps_target_per_second']:.0f}/s); "
        f"{bag['per_minute_nominal'] / 1e6:.1f} MB/min at the nominal rates "
        f"(recorded bytes per message of each topic, {bag['overhead_per_message']:.0f} B overhead each).",
        "",
        "## Offline speed and per-call costs",
        "",
        *table(
            ("figure", "value"),
            [(o["label"], f"{o['rate']:.1f}x real time") for o in results["offline"]]
            + [(c["label"], f"{c['us']:.2f} us") for c in results["calls"]],
        ),
    ]


def main() -> None:
    saved = json.loads(Path(sys.argv[1]).read_text())
    sys.stdout.write(render(saved["results"], saved["context"]))


if __name__ == "__main__":
    main()
