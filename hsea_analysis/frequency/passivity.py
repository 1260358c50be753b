"""Port passivity (positive realness) of the actuator's driving-point admittance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..linear.systems import RationalBatch, StateSpaceBatch, _roots, _trim
from ..params import Params
from .polys import _asymptotically_stable, _polyadd, _polymul
from .stability_margins import _grid
from .study import PASSIVITY_REL_TOL

__all__ = [
    "PassivityResult",
    "driving_point_impedance",
    "passivity_ideal",
    "passivity_statespace",
]


def driving_point_impedance(params: Params) -> RationalBatch:
    """Impedance ``Z(s) = F_env/V_load`` the environment sees, ideal inner loop.

    Returns
    -------
    RationalBatch (one row)
        ``Z(s) = m_load s + K_s Z_t / (s (Z_t + K_s))``.

    Notes
    -----
    With the exogenous inputs at rest (``F_r = 0``, ``x_r`` fixed, ``x_e = 0``),
    (25)-(27) give ``X_c = -F_s/Z_t`` and ``F_s = K_s (X_c - X_l)``, so
    ``F_s = -K_s Z_t/(Z_t + K_s) X_l``; the load obeys
    ``m_load s^2 X_l = F_s + F_env`` with ``F_env`` the force the environment
    applies.  The controlled actuator is therefore the load mass in parallel
    with the impedance model ``Z_t/s`` (a mass-damper-spring) in series with the
    physical spring ``K_s/s``: ``Re Z(jw) = B_t (K_s/w)^2 / |K_s/(jw) + Z_t/(jw)|^2``,
    non-negative exactly when ``B_t >= 0``.  The environment ``B_e s + K_e``
    closes the loop with characteristic polynomial ``Z_t Z_e + K_s(Z_t + Z_e)``,
    the same as :func:`ideal_loop`'s.
    """
    m, Ks = params.plant.m_load, params.plant.K_s
    imp = params.impedance
    Zt = np.array([[imp.M_t, imp.B_t, imp.K_t]])
    ZtKs = Zt + np.array([[0.0, 0.0, Ks]])
    # Z = (m s^2 (Zt + Ks) + Ks Zt) / (s (Zt + Ks))
    num = _polyadd(_polymul(np.array([[m, 0.0, 0.0]]), ZtKs), Ks * Zt)
    den = _polymul(np.array([[1.0, 0.0]]), ZtKs)
    return RationalBatch(num, den)


@dataclass(frozen=True)
class PassivityResult:
    """Positive-realness of a driving-point admittance ``Y = V/F`` of the controlled actuator.

    Attributes
    ----------
    verdict : str
        ``"passive"`` (Y stable and ``Re Y(jw) >= 0`` on the whole axis) or
        ``"not passive"``.
    bands : list of (float, float)
        Frequency bands [rad/s] where ``Re Y(jw) < 0``.
    min_re : float
        Smallest ``Re Y(jw) / max|Y|`` found.
    stable : bool
        All poles of ``Y`` in the open left half plane (a pole on the axis, marginal
        stability, counts as not stable).
    w, re_Y : ndarray
        The frequency grid [rad/s] and ``Re Y(jw)`` [m/(N s)] for plotting.
    ispassive : bool or None
        :func:`control.ispassive` on the same model (``None`` where it cannot run).
    """

    verdict: str
    bands: list
    min_re: float
    stable: bool
    w: np.ndarray
    re_Y: np.ndarray
    ispassive: bool | None
    label: str = ""

    def summary(self) -> dict:
        return {"label": self.label, "verdict": self.verdict,
                "bands_rad_s": [list(b) for b in self.bands],
                "min_normalised_re_Y": self.min_re, "stable": self.stable,
                "control_ispassive": self.ispassive}


def _negative_bands(w, re, tol):
    neg = re < -tol
    bands = []
    if np.any(neg):
        edges = np.diff(np.concatenate([[0], neg.astype(int), [0]]))
        starts = np.nonzero(edges == 1)[0]
        ends = np.nonzero(edges == -1)[0] - 1
        bands = [(float(w[s]), float(w[e])) for s, e in zip(starts, ends)]
    return bands


def _ispassive(sys) -> bool | None:
    try:
        import control as ct

        return bool(ct.ispassive(sys))
    except (ImportError, ModuleNotFoundError):
        return None


def passivity_ideal(params: Params, rel_tol: float = PASSIVITY_REL_TOL, use_control: bool = True
                    ) -> PassivityResult:
    """Positive-realness of the ideal loop's port admittance ``Y = 1/Z`` (see
    :func:`driving_point_impedance`), with the Colgate-Hogan reading.

    ``Re Y(jw)`` is evaluated on a grid that covers every pole and zero; a band
    is reported where ``Re Y < -rel_tol max|Y|``.  Stability of ``Y`` is checked
    from its poles (companion eigenvalues of ``Z``'s numerator).
    """
    Z = driving_point_impedance(params)
    Y = RationalBatch(Z.den, Z.num)
    g = _grid(Y, 200)
    w = g[0]
    Yw = Y.response(g)[0]
    re = Yw.real
    scale = np.max(np.abs(Yw))
    poles = _roots(_trim(Z.num))[0]
    stable = bool(_asymptotically_stable(poles[None])[0])
    bands = _negative_bands(w, re, rel_tol * scale)
    verdict = "passive" if stable and not bands else "not passive"
    isp = None
    if use_control:
        import control as ct

        isp = _ispassive(ct.ss(Y.to_control(0)))
    return PassivityResult(verdict, bands, float(np.min(re) / scale), stable, w, re, isp,
                           label="ideal inner loop")


def passivity_statespace(sys: StateSpaceBatch, label: str = "", rel_tol: float = PASSIVITY_REL_TOL,
                         use_control: bool = True) -> PassivityResult:
    """Positive-realness of row 0 of a state-space admittance batch (frequency scan + poles)."""
    g = _grid(sys, 200)[:1]
    w = g[0]
    Yw = sys.response(g)[0]
    scale = np.max(np.abs(Yw))
    re = Yw.real
    lam = np.linalg.eigvals(sys.A[0])
    stable = bool(_asymptotically_stable(lam[None], sys.dt)[0])
    bands = _negative_bands(w, re, rel_tol * scale)
    verdict = "passive" if stable and not bands else "not passive"
    isp = _ispassive(sys.to_control(0)) if use_control else None
    return PassivityResult(verdict, bands, float(np.min(re) / scale), stable, w, re, isp, label)


def _colgate_hogan_text(p: PassivityResult) -> str:
    if p.verdict == "passive":
        return ("The port admittance is positive real, so (Colgate and Hogan) the loop stays "
                "stable when coupled to any passive environment, whatever K_e >= 0, B_e >= 0.")
    return ("The port admittance is not positive real" +
            (f" (Re Y < 0 on {len(p.bands)} band(s))" if p.bands else " (unstable)") +
            ": some passive environment destabilises the coupled system (Colgate and Hogan); "
            "stability then depends on the environment and must be checked case by case.")
