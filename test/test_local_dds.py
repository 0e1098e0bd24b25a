"""Each run of this project on the machine gets a DDS domain no other run holds, in Python
(:func:`uvm_correction.ros.local_dds.default_domain`) and in the shell
(``scripts/ros_local_env.sh``), by the same lock files."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from ros_helpers import REPO_ROOT

from uvm_correction.ros.local_dds import DOMAIN_COUNT, DOMAIN_LOCKS

CLAIM = "from uvm_correction.ros.local_dds import default_domain; print(default_domain())"


@contextmanager
def all_held_but_one() -> Iterator[int]:
    """Hold every free domain lock but one (those other runs hold stay theirs); yield that one."""
    DOMAIN_LOCKS.mkdir(exist_ok=True)
    held: list[tuple[int, int]] = []  # (domain, descriptor)
    try:
        for domain in range(1, 1 + DOMAIN_COUNT):
            fd = os.open(DOMAIN_LOCKS / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            held.append((domain, fd))
        assert held, "every domain lock is held by other runs"
        free, free_fd = held.pop()  # released: the only id left to take
        os.close(free_fd)
        yield free
    finally:
        for _, fd in held:
            os.close(fd)


def _sourced(then: str, **env: str) -> subprocess.CompletedProcess[str]:
    """``bash -c "source scripts/ros_local_env.sh && <then>"`` without this run's ROS_DOMAIN_ID,
    with ``env`` added."""
    environment = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    return subprocess.run(
        ["bash", "-c", f"source scripts/ros_local_env.sh && {then}"],
        cwd=str(REPO_ROOT),
        env={**environment, **env},
        capture_output=True,
        text=True,
        check=True,
        timeout=30,
    )


def test_python_and_the_shell_take_the_one_domain_left() -> None:
    with all_held_but_one() as free:
        python = subprocess.run(
            [sys.executable, "-c", CLAIM], capture_output=True, text=True, check=True, timeout=30
        )
        assert int(python.stdout) == free, python
        shell = _sourced("echo $ROS_DOMAIN_ID")
        assert int(shell.stdout) == free, shell


def test_a_held_domain_is_not_taken_again_until_its_holder_ends() -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", CLAIM + "; import sys; sys.stdin.read()"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None
        taken = int(holder.stdout.readline())
        others = [
            int(
                subprocess.run(
                    [sys.executable, "-c", CLAIM], capture_output=True, text=True, check=True
                ).stdout
            )
            for _ in range(3)
        ]
        assert taken not in others, (taken, others)
    finally:
        holder.communicate("", timeout=30)
    fd = os.open(DOMAIN_LOCKS / f"{taken}.lock", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # free once the holder has ended
    finally:
        os.close(fd)


def test_a_domain_the_caller_chose_is_kept() -> None:
    assert _sourced("echo $ROS_DOMAIN_ID", ROS_DOMAIN_ID="142").stdout.strip() == "142"


def test_sourcing_the_script_leaves_the_shells_output_alone() -> None:
    """The lock taken in the shell must not redirect the shell's own stderr or stdout (a script's
    error messages would be lost)."""
    shell = _sourced("echo out && echo err >&2")
    assert (shell.stdout, shell.stderr) == ("out\n", "err\n"), shell
