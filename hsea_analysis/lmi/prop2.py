"""Proposition 2 (eqs. (21)-(24)): persistent excitation and the estimator's convergence rate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..params import Params
from .theorem1 import ideal_loop_A, ideal_loop_matrices

__all__ = [
    "PE_RATIO_THRESHOLD",
    "AdaptationRates",
    "Excitation",
    "adaptation_rates",
    "excitation",
    "ideal_adaptation_trajectory",
]

#: Persistent excitation is taken to hold on a window when the smallest eigenvalue of the
#: Gamma^-1-weighted Gramian is at least this fraction of the largest (condition number 1e3).
PE_RATIO_THRESHOLD = 1e-3



@dataclass(frozen=True)
class Excitation:
    """Excitation of a regressor over sliding windows: eigenvalues of ``int phi phi' dt``.

    Attributes
    ----------
    t_start : numpy.ndarray
        Window start times, s.
    window : float
        Window length T, s.
    lam_min, lam_max : numpy.ndarray
        Smallest / largest eigenvalue of ``int_{t}^{t+T} phi phi' dt`` per window (units
        of phi squared times s; for ``phi = (x_load - x_e, xdot_load)`` the matrix has
        entries in m^2 s, m^2 and m^2/s, so eigenvalues of the raw matrix mix units;
        :func:`adaptation_rates` uses the gain-weighted, unit-consistent form).
    """

    t_start: np.ndarray = field(repr=False)
    window: float
    lam_min: np.ndarray = field(repr=False)
    lam_max: np.ndarray = field(repr=False)
    matrices: np.ndarray = field(repr=False, default=None)

    def levels(self) -> dict:
        return {"window_s": self.window,
                "lam_min_min": float(np.min(self.lam_min)),
                "lam_min_max": float(np.max(self.lam_min)),
                "lam_min_last": float(self.lam_min[-1]),
                "lam_max_last": float(self.lam_max[-1])}


def _cumulative_outer(t, phi):
    """``C[k] = int_{t0}^{t_k} phi phi' dt`` by the trapezoidal rule, shape (N, n, n)."""
    outer = phi[:, :, None] * phi[:, None, :]
    dt = np.diff(t)[:, None, None]
    C = np.zeros_like(outer)
    C[1:] = np.cumsum(0.5 * (outer[1:] + outer[:-1]) * dt, axis=0)
    return C


def _check_traj(t, phi):
    t = np.asarray(t, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise ValueError(f"t must be a 1-D array of >= 3 times; got shape {t.shape}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t must be strictly increasing")
    if phi.ndim == 1:
        phi = phi[:, None]
    if phi.shape[0] != t.size:
        raise ValueError(f"phi must have shape (len(t), n) = ({t.size}, n); got {phi.shape}")
    return t, phi


def excitation(t, phi, window: float, step: float | None = None) -> Excitation:
    """Smallest eigenvalue of ``int_{s}^{s+T} phi phi' dt`` over sliding windows.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s.
    phi : array_like, shape (N, n)
        Regressor samples; for (21) ``phi = (x_load - x_e [m], xdot_load [m/s])``.
    window : float
        Window length T, s.
    step : float, optional
        Spacing of window starts, s (default T/4).

    Returns
    -------
    Excitation

    Notes
    -----
    Proposition 2 needs phi persistently exciting: ``int_t^{t+T} phi phi' >= a I``
    for some ``a, T > 0`` and all t (eq. (24) is only ``Vdot <= 0``).  The integral is
    the trapezoidal rule on the samples, linearly interpolated at window ends.
    """
    t, phi = _check_traj(t, phi)
    if not (0 < window <= t[-1] - t[0]):
        raise ValueError(f"window must be in (0, {t[-1] - t[0]}] s; got {window!r}")
    step = window / 4 if step is None else float(step)
    if step <= 0:
        raise ValueError(f"step must be > 0 s; got {step!r}")
    C = _cumulative_outer(t, phi)
    starts = np.arange(t[0], t[-1] - window + 1e-12 * window, step)
    n = phi.shape[1]
    Cf = C.reshape(len(t), -1)

    def at(s):
        return np.stack([np.interp(s, t, Cf[:, j]) for j in range(n * n)], axis=-1).reshape(
            len(s), n, n)

    M = at(starts + window) - at(starts)
    M = 0.5 * (M + np.swapaxes(M, 1, 2))
    ev = np.linalg.eigvalsh(M)
    return Excitation(starts, float(window), ev[:, 0], ev[:, -1], M)


@dataclass(frozen=True)
class AdaptationRates:
    """Predicted against observed convergence of the estimator (22).

    Attributes
    ----------
    t_start : numpy.ndarray
        Window starts, s.
    predicted_min, predicted_max : numpy.ndarray
        ``lambda_min / lambda_max`` of ``G^1/2 R G^1/2`` with ``R = (1/T) int phi phi' dt``
        over the window and ``G = Gamma^-1`` [1/s]: by averaging, ``eta = G^-1/2 theta~``
        decays no slower than predicted_min and no faster than predicted_max.
    observed : numpy.ndarray
        ``-(ln|eta(t+T)| - ln|eta(t)|) / T`` from the trajectory [1/s].
    observed_K, observed_B : numpy.ndarray
        The same for |K_e_hat - K_e| and |B_e_hat - B_e| separately.
    """

    t_start: np.ndarray = field(repr=False)
    window: float
    predicted_min: np.ndarray = field(repr=False)
    predicted_max: np.ndarray = field(repr=False)
    observed: np.ndarray = field(repr=False)
    observed_K: np.ndarray = field(repr=False)
    observed_B: np.ndarray = field(repr=False)

    def summary(self) -> dict:
        return {"window_s": self.window,
                "predicted_rate_min_mean_per_s": float(np.mean(self.predicted_min)),
                "predicted_rate_max_mean_per_s": float(np.mean(self.predicted_max)),
                "observed_rate_mean_per_s": float(np.mean(self.observed)),
                "observed_rate_K_mean_per_s": float(np.mean(self.observed_K)),
                "observed_rate_B_mean_per_s": float(np.mean(self.observed_B))}


def adaptation_rates(t, phi, theta_tilde, gain, window: float,
                     step: float | None = None) -> AdaptationRates:
    """Relate the excitation of phi to the convergence of ``theta~ = theta_hat - theta``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Times, s.
    phi : array_like, shape (N, 2)
        ``(x_load - x_e, xdot_load)`` (m, m/s).
    theta_tilde : array_like, shape (N, 2)
        ``(K_e_hat - K_e, B_e_hat - B_e)`` (N/m, N s/m).
    gain : array_like, shape (2,) or (2, 2)
        ``Gamma^-1`` of (22) (diagonal ``(gain_K, gain_B)`` in 1/(m^2 s), s/m^2).
    window : float
        Window length, s.

    Notes
    -----
    Eq. (22), ``theta~' = -G phi phi' theta~``; with ``eta = G^-1/2 theta~``,
    ``eta' = -G^1/2 phi phi' G^1/2 eta`` and ``|eta|^2 = theta~' Gamma theta~`` is V of (23).
    """
    t, phi = _check_traj(t, phi)
    th = np.asarray(theta_tilde, dtype=float)
    if th.shape != phi.shape:
        raise ValueError(f"theta_tilde must have the shape of phi {phi.shape}; got {th.shape}")
    G = np.asarray(gain, dtype=float)
    G = np.diag(G) if G.ndim == 1 else G
    if G.shape != (phi.shape[1],) * 2 or np.any(np.linalg.eigvalsh(0.5 * (G + G.T)) <= 0):
        raise ValueError(f"gain must be a positive definite {phi.shape[1]}x{phi.shape[1]} "
                         f"matrix (Gamma^-1); got {G!r}")
    w, V = np.linalg.eigh(0.5 * (G + G.T))
    Gh = V @ np.diag(np.sqrt(w)) @ V.T
    Ghi = V @ np.diag(1.0 / np.sqrt(w)) @ V.T
    ex = excitation(t, phi, window, step)
    Ms = Gh[None] @ (ex.matrices / window) @ Gh[None]
    ev = np.linalg.eigvalsh(0.5 * (Ms + np.swapaxes(Ms, 1, 2)))
    eta = th @ Ghi.T
    norm = np.linalg.norm(eta, axis=1)

    def rate(y):
        a = np.interp(ex.t_start, t, y)
        b = np.interp(ex.t_start + window, t, y)
        with np.errstate(divide="ignore", invalid="ignore"):
            return -(np.log(b) - np.log(a)) / window

    return AdaptationRates(ex.t_start, window, ev[:, 0], ev[:, -1], rate(norm),
                           rate(np.abs(th[:, 0])), rate(np.abs(th[:, 1])))


def ideal_adaptation_trajectory(params: Params, *, t_final: float | None = None,
                                n: int = 4001) -> dict:
    """The adaptive case of section 4.3 with Proposition 1's ideal inner loop.

    Integrates the ideal loop of :func:`ideal_loop_matrices` (``x_cyl = x_c =
    x_r + x_p``) together with the estimator (22), with
    ``x_r = x_e + F_r / K_es_hat`` and ``K_es_hat = K_e_hat K_s / (K_e_hat + K_s)``
    (eqs. (28)-(29)), the force reference of Fig. 3 and the measured contact force
    ``F_e = K_e (x_load - x_e) + B_e xdot_load``.  This is a reduced model (no
    hydraulics), not the simulator; it gives phi(t) and theta~(t) for
    :func:`excitation` and :func:`adaptation_rates` until a simulation is supplied.

    Returns
    -------
    dict with ``t`` [s], ``phi`` (N, 2), ``theta_tilde`` (N, 2), ``K_e_hat``, ``B_e_hat``.
    """
    from scipy.integrate import solve_ivp

    from ..model.reference import force_reference

    env, ad, pl = params.environment, params.adaptation, params.plant
    A = ideal_loop_A(params, env.K_e, env.B_e)
    _, _, _, Bu = ideal_loop_matrices(params)
    G = np.array([ad.gain_K, ad.gain_B])
    tf = params.run.t_final if t_final is None else float(t_final)

    def f(t, y):
        x, th = y[:4], y[4:]
        Kh = max(th[0], 1e-9 * pl.K_s)
        Kes = Kh * pl.K_s / (Kh + pl.K_s)
        Fr = float(force_reference(t, params.reference, order=0)[0])
        xr = env.x_e + Fr / Kes
        dx = A @ x + Bu @ np.array([Fr, xr, env.K_e * env.x_e])
        phi = np.array([x[2] - env.x_e, x[3]])
        Fe = env.K_e * phi[0] + env.B_e * phi[1]
        Fe_hat = th @ phi
        dth = -G * phi * (Fe_hat - Fe)
        return np.concatenate([dx, dth])

    y0 = np.concatenate([np.zeros(4), [ad.K_e_hat0, ad.B_e_hat0]])
    y0[2] = env.x_e
    t = np.linspace(0.0, tf, n)
    sol = solve_ivp(f, (0.0, tf), y0, t_eval=t, method="LSODA", rtol=1e-9, atol=1e-12,
                    max_step=params.reference.t_rise / 200)
    if not sol.success:
        raise RuntimeError(f"ideal adaptive loop integration failed: {sol.message}")
    Y = sol.y.T
    phi = np.column_stack([Y[:, 2] - env.x_e, Y[:, 3]])
    th = np.column_stack([Y[:, 4] - env.K_e, Y[:, 5] - env.B_e])
    return {"t": t, "phi": phi, "theta_tilde": th, "K_e_hat": Y[:, 4], "B_e_hat": Y[:, 5],
            "source": "ideal inner loop (x_cyl = x_c) with adaptive x_r; no hydraulics"}
