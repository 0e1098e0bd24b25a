"""The local-DDS environment: discovery confined to this machine, a domain of the run's own.

Fast DDS would otherwise multicast on every interface and meet every other
run on the machine. ``scripts/ros_local_env.sh`` sets the same for shells;
Python (tests, benchmarks, launchers) uses :func:`local_dds_env` for a child's
environment and :func:`use_local_dds` for its own, before rclpy is imported.
Importing this module imports nothing of ROS.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import MutableMapping
from pathlib import Path

LOCAL_DDS: dict[str, str] = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
"""Always set."""
REMOVED = ("ROS_STATIC_PEERS",)
"""Always unset: a static peer would be reached off this machine."""
DEFAULTS: dict[str, str] = {
    "RMW_IMPLEMENTATION": "rmw_fastrtps_cpp",
    "ROS_LOG_DIR": str(Path(tempfile.gettempdir()) / "uvm_correction_ros_log"),
}
"""Set unless the caller chose otherwise."""


def default_domain(offset: int = 1) -> int:
    """``offset + pid % 100``: the shell script's choice (1..100), or another range of 100 ids."""
    return offset + os.getpid() % 100


def configure(
    env: MutableMapping[str, str],
    *,
    domain: int | None = None,
    fallback_domain: int | None = None,
    log_dir: str | None = None,
    pick_domain: bool = True,
) -> MutableMapping[str, str]:
    """Put the local-DDS settings into ``env`` (in place) and return it.

    ``domain`` replaces any ROS_DOMAIN_ID; without it a ROS_DOMAIN_ID already in
    ``env`` stays, else ``fallback_domain`` (default :func:`default_domain`) is
    set, unless ``pick_domain`` is False (the choice is left to a later call).
    ``log_dir`` is the ROS_LOG_DIR default instead of :data:`DEFAULTS`'.
    """
    env.update(LOCAL_DDS)
    for name in REMOVED:
        env.pop(name, None)
    if domain is not None:
        env["ROS_DOMAIN_ID"] = str(domain)
    elif pick_domain:
        env.setdefault("ROS_DOMAIN_ID", str(default_domain() if fallback_domain is None else fallback_domain))
    for name, value in DEFAULTS.items():
        env.setdefault(name, log_dir if name == "ROS_LOG_DIR" and log_dir is not None else value)
    return env


def local_dds_env(
    *, domain: int | None = None, fallback_domain: int | None = None, log_dir: str | None = None, **extra: str
) -> dict[str, str]:
    """A copy of this process's environment with the local-DDS settings (:func:`configure`) and ``extra``."""
    env = dict(os.environ)
    configure(env, domain=domain, fallback_domain=fallback_domain, log_dir=log_dir)
    env.update(extra)
    return env


def use_local_dds(
    *,
    domain: int | None = None,
    fallback_domain: int | None = None,
    log_dir: str | None = None,
    pick_domain: bool = True,
) -> None:
    """The local-DDS settings in this process's own environment (before rclpy is imported)."""
    configure(
        os.environ, domain=domain, fallback_domain=fallback_domain, log_dir=log_dir, pick_domain=pick_domain
    )
