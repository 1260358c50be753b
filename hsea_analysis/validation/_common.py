"""Small helpers shared by the validation modules: logged runs, phase wrapping, JSON-clean values."""

from __future__ import annotations

import math

import numpy as np

from ..model.hydraulics import series_stiffness
from ..model.layout import K_S, KHAT, X_E, XP
from ..model.reference import reference_samples, set_reference
from ..params import Params
from ..sim import run_custom

__all__ = ["_clean", "_wrap_deg", "run_logged"]


def run_logged(params: Params, controller: str, P, X0, *, kind: int, rp, t_final,
               continuous: bool, dt: float | None = None, substeps: int | None = None):
    """Closed-loop runs of :func:`hsea_analysis.sim.run_custom` under per-run references.

    ``kind``: :data:`~hsea_analysis.model.reference.REF_SINE` (``rp = (F0, amplitude,
    omega)``), ``REF_STEP`` (``rp = (F0, dF, t0, t_rise)``) or ``REF_PAPER``; ``rp`` has one
    row per run, ``t_final`` one length per run [s].

    Returns
    -------
    t : list of ndarray
        Sample times per run [s].
    logs : list of ndarray, shape (n_j + 1, 3)
        ``(F_s [N], x_cyl [m], x_c [m])`` at the samples (NaN after a failure), with the
        commanded position ``x_c = x_e + F_r / K_es_hat + x_p`` of (28).
    status : ndarray of int
    """
    RP = np.atleast_2d(np.asarray(rp, float))
    Ps = np.array([set_reference(P, kind, row) for row in RP])
    ts, Xs, S = run_custom(params, controller, Ps, X0, t_final=t_final, continuous=continuous,
                           dt=dt, substeps=substeps)
    logs = []
    for Pj, t, X in zip(Ps, ts, Xs):
        F_r = reference_samples(t, Pj)[:, 0]
        Kes = series_stiffness(X[:, 5 + KHAT], Pj[K_S])
        logs.append(np.column_stack([Pj[K_S] * (X[:, 1] - X[:, 0]), X[:, 1],
                                     Pj[X_E] + F_r / Kes + X[:, 5 + XP]]))
    return ts, logs, S


def _wrap_deg(d):
    return (np.asarray(d, float) + 180.0) % 360.0 - 180.0


def _clean(v):
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v
