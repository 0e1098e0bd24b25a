"""Reading a ROS 2 params file as a node would see it, without ROS.

A params file has a section per node (``cmt:``, or ``/cmt:``) and may have a
``/**:`` section that every node reads: the graph files keep each arm and frame
value once there (``config/*_graph.yaml``). A node's values are the ``/**``
section's overlaid by its own (its own win), which is what rcl gives a node whose
own section follows the wildcard one.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

WILDCARD = "/**"


class ParamsFileError(ValueError):
    """A params file that cannot be read; the message names the file."""


def load_params_file(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as error:
        raise ParamsFileError(f"params file {path}: cannot read it: {error}") from None
    if not isinstance(data, dict):
        raise ParamsFileError(f"params file {path}: not a mapping of node sections")
    return data


def node_values(data: dict[str, Any], node: str) -> dict[str, Any]:
    """The values ``node`` gets from a loaded params file: ``/**`` then its own section."""
    values: dict[str, Any] = {}
    for key in (WILDCARD, node, f"/{node}"):
        section = data.get(key) or {}
        values.update(section.get("ros__parameters") or {} if isinstance(section, dict) else {})
    return values


def keyed_under(data: dict[str, Any], namespace: str) -> dict[str, Any]:
    """The sections keyed by the nodes' full names under ``namespace`` (a plain ``cmt:`` key
    reaches only ``/cmt``, not a ``cmt`` in a namespace); ``/**`` and full names stay."""
    prefix = "/" + namespace.strip("/")
    return {key if key.startswith("/") else f"{prefix}/{key}": value for key, value in data.items()}
