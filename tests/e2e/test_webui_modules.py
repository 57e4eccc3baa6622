"""The workstation's pure modules (geometry, box timing, scaling, SSE parsing) under node's test runner."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from services.backend.config import REPO_ROOT


def test_webui_modules_pass_their_node_tests() -> None:
    node = shutil.which("node")
    if node is None:
        pytest.fail("node is missing (the web UI's build needs it too)")
    done = subprocess.run(
        [node, "--test", "test/"], cwd=REPO_ROOT / "webui", capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "# fail 0" in done.stdout


def test_webui_sources_pass_eslint() -> None:
    eslint = REPO_ROOT / "webui" / "node_modules" / ".bin" / "eslint"
    if not eslint.is_file():
        pytest.fail("webui/node_modules is not installed: run `make webui` (cd webui && npm ci)")
    done = subprocess.run(
        [str(eslint), "--max-warnings", "0", "."],
        cwd=REPO_ROOT / "webui",
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
