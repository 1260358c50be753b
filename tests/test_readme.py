"""README.md: its Python API lines run as written (a doctest) and its commands are what CI runs."""

from __future__ import annotations

import doctest
import re
from pathlib import Path

import hsea_analysis

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def test_readme_python_api_runs():
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README.md has no ```python block"
    parser = doctest.DocTestParser()
    test = parser.get_doctest("\n".join(blocks), {}, "README.md", str(README), 0)
    assert len(test.examples) >= 8
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} README examples failed"


def test_package_docstring_names_the_readme_entry_points():
    doc = hsea_analysis.__doc__
    for name in ("load_params", "paper_params", "ideal_loop", "margins", "run_checks", "simulate"):
        assert name in doc
        assert callable(getattr(hsea_analysis, name))
    assert "simulate(params, controller" in doc


def test_ci_runs_both_readme_commands():
    """.ci/run holds README's two commands to the letter, the report one first."""
    text = README.read_text(encoding="utf-8")
    cmds = re.findall(r"```\n(python3 -m venv .venv && [^\n]+)\n```", text)
    assert len(cmds) == 2, cmds
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    positions = [ci.find(c) for c in cmds]
    assert all(p >= 0 for p in positions), f"not in .ci/run as written: {cmds}"
    assert positions[0] < positions[1], "the report command must run before the tests"
    assert "hsea-report" in cmds[0] and "pytest" in cmds[1]


def test_first_simulation_a_user_tries_says_why_it_fails_and_what_to_pass():
    """README: the default (sampled) C1 run raises, naming the sampling and the alternatives."""
    import pytest

    from hsea_analysis.sim import SimulationError, simulate

    p = hsea_analysis.paper_params()
    with pytest.raises(SimulationError) as err:
        simulate(p, "C1", "adaptive", t_final=0.2)
    msg = str(err.value)
    assert "divergence" in msg and f"dt = {p.run.dt:.3g} s" in msg
    assert "continuous=True" in msg and "on_failure='flag'" in msg
    # and the advice is right: the continuous law runs through the same window
    assert not simulate(p, "C1", "adaptive", t_final=0.2, continuous=True).failed
