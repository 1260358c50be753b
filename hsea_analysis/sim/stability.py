"""RK4 step-size stability of the plant for a run, and the settling time of a force error."""

from __future__ import annotations

import math

import numpy as np

from ..model.layout import idx
from . import kernel as _k

__all__ = ["settling_time", "rk4_stability"]


#: RK4 is stable for a mode ``lambda`` iff ``|R(h lambda)| <= 1``,
#: ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``; the real-axis limit is ``h |lambda| = 2.785``.
_RK4_REAL_LIMIT = 2.785


def settling_time(t, E, band: float, t_from: float) -> float:
    """Time after ``t_from`` [s] from which ``|E| <= band`` for the rest of the run [s].

    Returns 0.0 if ``|E|`` never leaves the band after ``t_from`` and ``nan`` if it is outside the
    band at the last sample (never settles).
    """
    t = np.asarray(t)
    out = np.abs(np.asarray(E)) > band
    out &= t >= t_from
    if not out.any():
        return 0.0
    last = int(np.nonzero(out)[0][-1])
    if last == len(t) - 1:
        return math.nan
    return float(t[last + 1] - t_from)


def _rk4_amp(z):
    return np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24)


def _plant_jacobian(P: np.ndarray, x: np.ndarray, t: float = 0.0) -> np.ndarray:
    """Central-difference Jacobian of the compiled plant rhs (8) at ``x``, ``w_p = 0`` [1/s]."""
    J = np.empty((5, 5))
    a, b = np.empty(5), np.empty(5)
    scale = (1e-3, 1e-3, 1e-3, 1e-3, 1.0)  # m, m, m/s, m/s, N
    for j in range(5):
        h = 1e-6 * max(abs(float(x[j])), scale[j])
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        _k.plant_rhs(t, xp, 0.0, P, a)
        _k.plant_rhs(t, xm, 0.0, P, b)
        J[:, j] = (a - b) / (2 * h)
    return J


def rk4_stability(P: np.ndarray, x0, dt: float, substeps: int, t_final: float) -> dict:
    """Check the plant step ``h = dt / substeps`` against the RK4 stability region.

    The plant (8) is linearised at ``x0`` (``w_p = 0``) with the stiffness ``K_e`` and, if the
    switch falls inside the run, ``K_e_final``.  A damped mode ``lambda`` (``Re lambda < 0``) is
    integrated stably iff ``|R(h lambda)| <= 1`` with the RK4 amplification
    ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24`` (real-axis limit ``h |lambda| = 2.785``, imaginary
    axis ``2 sqrt 2``); growing modes of the plant itself are not the integrator's fault.

    Returns
    -------
    dict
        ``ok``, ``checked`` (False if ``x0`` is not finite: then ``ok`` and nothing was
        checked), ``lambda_fastest`` ([re, im] of the largest ``|lambda|`` [rad/s]),
        ``h_lambda_max`` (``h |lambda|`` of it), ``amplification_max`` (largest ``|R(h lambda)|``
        over damped modes), ``substeps``, ``substeps_needed`` (fewest RK4 steps per ``dt`` with
        every damped mode inside the region: a stability bound, not an accuracy bound), ``K_e``.
    """
    x = np.asarray(x0, dtype=float)[:5].copy()
    if not np.all(np.isfinite(x)):  # the kernel reports the non-finite state itself
        return {"ok": True, "checked": False, "lambda_fastest": [math.nan, math.nan],
                "h_lambda_max": math.nan, "amplification_max": math.nan,
                "substeps": int(substeps), "substeps_needed": None, "K_e": float(P[idx("K_e")])}
    cases = [P]
    if P[idx("t_switch")] <= t_final and P[idx("K_e_final")] != P[idx("K_e")]:
        P2 = P.copy()
        P2[idx("K_e")] = P2[idx("K_e_final")]
        cases.append(P2)
    ev, ke = [], []
    for Pc in cases:
        e = np.linalg.eigvals(_plant_jacobian(Pc, x))
        ev.extend(e.tolist())
        ke.extend([float(Pc[idx("K_e")])] * len(e))
    ev = np.array(ev)
    damped = ev[ev.real < 0]
    h = dt / substeps
    jf = int(np.argmax(np.abs(ev)))
    amp = float(np.max(_rk4_amp(h * damped))) if len(damped) else 0.0
    need = 1
    if len(damped) and np.all(np.isfinite(damped)):
        need = max(1, math.ceil(dt * float(np.max(np.abs(damped))) / 3.0))  # outside |z| > 2.97
        while np.max(_rk4_amp(dt / need * damped)) > 1 + 1e-12:
            need += 1
    return {"ok": bool(amp <= 1 + 1e-12), "checked": True,
            "lambda_fastest": [float(ev[jf].real), float(ev[jf].imag)],
            "h_lambda_max": float(h * abs(ev[jf])), "amplification_max": amp,
            "substeps": int(substeps), "substeps_needed": int(need), "K_e": ke[jf]}


def _rk4_message(rk, dt: float) -> str:
    lam = complex(*rk["lambda_fastest"])
    return (f"RK4 step outside its stability region: K_e = {rk['K_e']:.3g} N/m gives a plant mode "
            f"|lambda| = {abs(lam):.3g} rad/s ({lam.real:.3g}{lam.imag:+.3g}j); RK4 with "
            f"run.substeps = {rk['substeps']} per {dt * 1e3:.3g} ms has h |lambda| = "
            f"{rk['h_lambda_max']:.3g} (|R(h lambda)| = {rk['amplification_max']:.3g} > 1; "
            f"real-axis limit {_RK4_REAL_LIMIT}) and needs run.substeps >= {rk['substeps_needed']}")
