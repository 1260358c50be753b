"""tests/_warm_kernels.py (run by conftest.py before a parallel session) really compiles or
loads every kernel it names, and its two parts together cover them all."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from _child import child_env
from _determinism import RECORD_ENV
from _warm_kernels import KERNELS

HERE = Path(__file__).resolve().parent


def test_both_parts_run_and_together_reach_every_kernel(tmp_path):
    """... and, after this session's kernel warm-up (an xdist session), neither part records
    a determinism first run: they loaded the kernels, not compiled them."""
    warmed = RECORD_ENV in os.environ  # set by conftest's warm-up, inherited by the workers
    env = child_env(**{RECORD_ENV: str(tmp_path)})
    reached = set()
    for part in (0, 1):
        r = subprocess.run([sys.executable, str(HERE / "_warm_kernels.py"), str(part)], env=env,
                           capture_output=True, text=True, timeout=600, check=False)
        assert r.returncode == 0, r.stderr[-3000:]
        reached |= set(r.stdout.split())
    assert reached == {f"{m}.{f}" for m, fns in KERNELS for f in fns}
    if warmed:  # this session's warm-up filled numba's cache (not so with -n 0, say)
        assert list(tmp_path.iterdir()) == [], "a part compiled kernels the warm-up cached"
