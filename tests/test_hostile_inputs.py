"""Every hostile or mistaken input of tests/hostile_inputs.py, through the real command line
(`python -m windtwin ...` in a subprocess): exit status 2, one line on stderr naming what was
expected, no traceback, and short output (an alias bomb or a 100 kB argument is never printed in full)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_inputs import CASES, materialise  # noqa: E402

MAX_STDERR = 1000  # characters: one line naming field, value and the bound with its reason


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_input_is_one_line_and_exit_status_2(case, tmp_path):
    argv, env = materialise(case, tmp_path)
    result = subprocess.run([sys.executable, "-m", "windtwin", *argv], capture_output=True, text=True,
                            timeout=120, cwd=tmp_path, env={**os.environ, **env})
    err = result.stderr
    assert result.returncode == 2, (case.name, result.returncode, err[-2000:])
    assert "Traceback" not in err and "FATAL" not in err, err[-2000:]
    assert len(err) <= MAX_STDERR and err.count("\n") == 1, err[:2000]
    assert err.startswith("windtwin ") and "expected" in err, err
    assert len(result.stdout) <= MAX_STDERR, result.stdout[:2000]
