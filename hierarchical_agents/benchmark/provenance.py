"""Where and with what a cell ran: package version, git commit, platform.

Training is repeatable bit for bit on one machine with one set of libraries
(tests/agents/test_save_load.py), not across them: another CPU or another
release of torch or NumPy rounds some float operations differently, and a
learning run, chaotic in its parameters, drifts from there to another model.
So each cell records the platform it ran on beside the code it ran, and two
cells' numbers are comparable bit for bit only when both agree.
"""

from __future__ import annotations

import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

from mixed_autonomy_env import __version__

RECORDED_PACKAGES = (
    "torch",
    "torch_geometric",
    "stable_baselines3",
    "numpy",
    "gymnasium",
    "pettingzoo",
    "highway-env",
)
"""Distributions whose release can change a cell's numbers."""


def git_commit() -> str | None:
    """The commit of the package's git checkout; None outside one."""
    try:
        proc = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() or None


def cpu_model() -> str:
    """The CPU's model name (Linux ``/proc/cpuinfo``), else the architecture."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def platform_record() -> dict[str, Any]:
    """Python, CPU and the :data:`RECORDED_PACKAGES` releases of this process."""
    packages = {}
    for name in RECORDED_PACKAGES:
        try:
            packages[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            packages[name] = None
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpu": cpu_model(),
        "packages": packages,
    }


def provenance() -> dict[str, Any]:
    """The ``version``, ``git_commit`` and ``platform`` a cell's record keeps."""
    return {
        "version": __version__,
        "git_commit": git_commit(),
        "platform": platform_record(),
    }
