"""The documentation site builds without a warning (broken links, stale API),
and the README reads right on a package index page."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_docs__mkdocs_builds_in_strict_mode(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    api = (tmp_path / "api" / "agents" / "index.html").read_text()
    assert "GDDQN" in api and "train_step" in api  # generated from the docstrings


def test_readme__links_resolve_on_a_package_index_page():
    # A package index renders the README without the repository beside it, so
    # a relative link there is broken; paths are written as plain text.
    readme = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)]+)\)", readme)
    relative = [t for t in targets if not re.match(r"https?://|#", t)]
    assert not relative, f"relative links in README.md: {relative}"
    for path in re.findall(r"`((?:docs/)?[\w/-]+\.(?:md|cff))`", readme):
        assert (ROOT / path).exists(), f"README names a missing file: {path}"
