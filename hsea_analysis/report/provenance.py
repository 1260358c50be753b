"""Provenance of a report: package version, the project's own git commit, parameter-file hash
and the versions of the libraries that computed it (the reproducibility section)."""

from __future__ import annotations

import platform
import re
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from .document import Cell, Section, Table
from .stages import Context

__all__ = ["DEPENDENCIES", "reproducibility_info", "section_reproducibility"]

DEPENDENCIES = ("numpy", "scipy", "sympy", "control", "cvxpy", "clarabel", "scs", "matplotlib",
                "pint", "rich", "typst", "latex2mathml", "numba", "jsonschema", "pypdf")


def _git_info() -> dict:
    """Commit of the project's own checkout: the git work tree whose top level holds this
    very ``hsea_analysis`` folder and a tracked pyproject.toml naming the project.

    An installed copy inside some other repository (site-packages in a project's .venv)
    gives ``None``, not that repository's HEAD.
    """
    pkg = Path(__file__).resolve().parents[1]
    none = {"commit": None, "dirty": None}

    def git(*args):
        return subprocess.run(["git", "-C", str(pkg), *args], capture_output=True, text=True,
                              timeout=10, check=False)

    try:
        top = git("rev-parse", "--show-toplevel")
        if top.returncode != 0 or not top.stdout.strip():
            return none
        root = Path(top.stdout.strip()).resolve()
        if (root / "hsea_analysis").resolve() != pkg:
            return none
        try:
            pyproject = (root / "pyproject.toml").read_text(encoding="utf-8")
        except OSError:
            return none
        if not re.search(r'(?m)^name\s*=\s*"hsea_analysis"', pyproject):
            return none
        tracked = git("ls-files", "--error-unmatch", "--", str(root / "pyproject.toml"),
                      str(pkg / "__init__.py"))
        commit = git("rev-parse", "HEAD")
        if tracked.returncode != 0 or commit.returncode != 0:
            return none
        status = git("status", "--porcelain", "--untracked-files=no")
        return {"commit": commit.stdout.strip(),
                "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}
    except (OSError, subprocess.SubprocessError):
        return none


def reproducibility_info(ctx: Context) -> dict:
    """Package version, git commit, parameter-file hash and dependency versions."""
    from .. import __version__

    deps = {}
    for name in DEPENDENCIES:
        try:
            deps[name] = version(name)
        except PackageNotFoundError:
            deps[name] = None
    git = _git_info()
    return {
        "package_version": __version__,
        "git_commit": git["commit"],
        "git_dirty": git["dirty"],
        "parameter_file": ctx.params.source_path,
        "parameter_file_sha256": ctx.params.source_sha256,
        "python": platform.python_version(),
        "dependencies": deps,
    }


def section_reproducibility(ctx: Context) -> Section:
    """Reproducibility footer: what produced this report."""
    info = reproducibility_info(ctx)
    commit = info["git_commit"] or "none (not a git checkout)"
    if info["git_dirty"]:
        commit += " (working tree has uncommitted changes)"
    rows = [("hsea_analysis version", info["package_version"]), ("git commit", commit),
            ("parameter file", info["parameter_file"]),
            ("parameter file sha256", info["parameter_file_sha256"]),
            ("Python", info["python"])]
    rows += [(name, v or "not installed") for name, v in info["dependencies"].items()]
    table = Table(("item", "value"), tuple((Cell(a), Cell(b, style="mono")) for a, b in rows),
                  widths=(1.5, 4))
    return Section("reproducibility", "Reproducibility", (table,),
                   json_key="reproducibility", json_value=info, appendix=True)
