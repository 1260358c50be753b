"""hsea_analysis: first-principles verification of HSEA force-tracking impedance control.

Entry points (the README's "Python API" runs these lines as a doctest):

``load_params(path)`` / ``paper_params()``
    A frozen, unit-checked :class:`Params` from a TOML file, or the paper's set.
``ideal_loop(params, K_e, B_e)`` and ``margins(loop.L)``
    The impedance loop of Theorem 1 for environment stiffness ``K_e`` [N/m] and damping
    ``B_e`` [N s/m], and its gain, phase, disk and delay margins (python-control's
    definitions, batched).
``simulate(params, controller, scenario, continuous=False)``
    One run of the nonlinear actuator under C1-C4 (sampled at ``params.run.dt`` with a
    zero-order hold unless ``continuous=True``).
``run_checks(params)``
    The symbolic verification ledger: one :class:`~hsea_analysis.checks.Check` per claim
    checked, each with a computed ``verdict``.
``hsea-report``
    The command line that builds the full report (HTML, PDF, summary.json).

Examples
--------
>>> import hsea_analysis as hsea
>>> p = hsea.paper_params()
>>> p.plant.K_s          # every value in SI units: N/m
10000.0
"""

from importlib.metadata import PackageNotFoundError, version

# first: numba caches of this package keyed on each kernel's import closure (loads no numba)
from . import _jitcache  # noqa: F401
from .params import ParameterError, Params, load_params, paper_params

__all__ = ["ParameterError", "Params", "load_params", "paper_params", "ideal_loop", "margins",
           "run_checks", "simulate", "__version__"]

try:
    __version__ = version("hsea_analysis")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

# the numeric entry points are imported on first use, so that ``import hsea_analysis`` (and
# ``hsea-report params``) stays fast and does not load numba, cvxpy or sympy
_LAZY = {
    "ideal_loop": "hsea_analysis.frequency.ideal",
    "margins": "hsea_analysis.frequency.stability_margins",
    "run_checks": "hsea_analysis.ledger",
    "simulate": "hsea_analysis.sim",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hsea_analysis' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
