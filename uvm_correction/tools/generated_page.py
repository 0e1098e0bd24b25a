"""The command line of a generated docs page: write it, or ``--check`` that it is current."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path


def page_main(
    prog: str,
    description: str,
    page: Path,
    command: str,
    render: Callable[[], str],
    argv: Sequence[str] | None,
) -> int:
    """Write ``render()`` to ``page`` (or ``--output``); with ``--check`` return 1, naming ``command``,
    if the page differs from it."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--output", type=Path, default=page, help=f"page to write (docs/{page.name})")
    parser.add_argument("--check", action="store_true", help="compare with the page instead of writing it")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = args.output.read_text(encoding="utf-8") if args.output.is_file() else ""
        if current != text:
            print(f"{args.output} is stale: run `{command}`", file=sys.stderr)
            return 1
        return 0
    args.output.write_text(text, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0
