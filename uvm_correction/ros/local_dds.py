"""The local-DDS environment: discovery confined to this machine, a domain of the run's own.

Fast DDS would otherwise multicast on every interface and meet every other
run on the machine. ``scripts/ros_local_env.sh`` sets the same for shells;
Python (tests, benchmarks, launchers) uses :func:`local_dds_env` for a child's
environment and :func:`use_local_dds` for its own, before rclpy is imported.
A run's domain is one no other run of this project holds: :func:`default_domain`
(and the shell script) take the first free id from the process id's own and hold
it by an advisory lock on a file in :data:`DOMAIN_LOCKS` while the process lives;
its children inherit the id.
Importing this module imports nothing of ROS.
"""

from __future__ import annotations

import fcntl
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


DOMAIN_LOCKS = Path(tempfile.gettempdir()) / "uvm_correction_domains"
"""One lock file per domain id held; ``scripts/ros_local_env.sh`` takes the same locks."""
DOMAIN_COUNT = 100
_held: dict[int, int] = {}  # domain id -> the locked file's descriptor, kept open for the process's life


def default_domain(offset: int = 1) -> int:
    """A domain id in ``offset .. offset + 99`` that no other run of this project holds, from
    ``offset + pid % 100`` on, held for this process's life (module text); ``offset + pid % 100``
    if every one is held or the locks cannot be taken."""
    own = os.getpid() % DOMAIN_COUNT
    try:
        DOMAIN_LOCKS.mkdir(exist_ok=True)
    except OSError:
        return offset + own
    for step in range(DOMAIN_COUNT):
        domain = offset + (own + step) % DOMAIN_COUNT
        if domain in _held:
            return domain
        try:
            fd = os.open(DOMAIN_LOCKS / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        except OSError:
            break
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _held[domain] = fd
        return domain
    return offset + own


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
