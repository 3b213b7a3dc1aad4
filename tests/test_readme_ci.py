from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _fenced_block_after(heading: str) -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split(f"\n{heading}\n", 1)[1]
    match = re.search(r"```(?:bash)?\n(.*?)\n```", section, flags=re.DOTALL)
    assert match is not None, f"no fenced block under {heading!r}"
    return match.group(1).strip()


def test_ci_run__executes_the_readme_test_command_verbatim() -> None:
    command = _fenced_block_after("## Run the tests")
    assert command.startswith("python3.11 -m venv .venv")
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert command in script


def test_ci_run__is_strict_bash() -> None:
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert script.startswith("#!/usr/bin/env bash\n")
    assert "set -euo pipefail" in script


def test_readme__installs_the_cpu_torch_pin_before_the_package() -> None:
    for heading in ("## Run the benchmark (main job)", "## Run the tests"):
        command = _fenced_block_after(heading)
        assert command.index("pip install torch==2.13.0") < command.index(
            "pip install -e"
        )
