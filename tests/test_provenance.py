"""Provenance: ``git_commit`` names the project's own checkout, never another repository's HEAD."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

_PROBE = ("import json; from hsea_analysis.report.provenance import _git_info; "
          "print(json.dumps(_git_info()))")


def _git(cwd, *args):
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=True,
                          env={**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t",
                               "GIT_COMMITTER_NAME": "t", "GIT_COMMITTER_EMAIL": "t@t"})


def _probe(site: Path) -> dict:
    import json

    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True,
                         check=True, env={**os.environ, "PYTHONPATH": str(site)}, cwd=site)
    return json.loads(out.stdout)


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_copy_inside_another_repository_has_no_commit(tmp_path):
    """A copy of the package in site-packages of some other project's .venv (a git checkout of
    that project) gives git_commit = None, not that project's HEAD."""
    other = tmp_path / "other_project"
    site = other / ".venv" / "lib" / "site-packages"
    shutil.copytree(ROOT / "hsea_analysis", site / "hsea_analysis",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (other / "pyproject.toml").write_text('[project]\nname = "other"\n', encoding="utf-8")
    _git(other, "init", "-q")
    _git(other, "add", "-A")
    _git(other, "commit", "-qm", "other project, with a venv in its tree")
    info = _probe(site)
    assert info == {"commit": None, "dirty": None}


@pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")
def test_project_checkout_gives_its_head(tmp_path):
    """A git checkout of the project itself gives its HEAD, and dirty when a tracked file
    changed."""
    repo = tmp_path / "hsea_checkout"
    shutil.copytree(ROOT / "hsea_analysis", repo / "hsea_analysis",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", repo / "pyproject.toml")
    _git(repo, "init", "-q")
    _git(repo, "add", "-A")
    _git(repo, "commit", "-qm", "the project")
    head = _git(repo, "rev-parse", "HEAD").stdout.strip()
    assert _probe(repo) == {"commit": head, "dirty": False}
    with open(repo / "pyproject.toml", "a", encoding="utf-8") as fh:
        fh.write("\n# changed\n")
    assert _probe(repo) == {"commit": head, "dirty": True}
