"""Steady-state error: Theorem 1's (34), corrected and printed, against simulated K_e sweeps."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.hydraulics import series_stiffness
from ..model.layout import idx
from ..model.reference import REF_PAPER
from ..params import Params
from ._common import run_logged
from .study import (
    DENSE_N_K_E,
    ESS_K_E_CANDIDATES,
    ESS_K_E_MAX_OF_K_E,
    ESS_K_E_MIN,
    ESS_LAST_WINDOW_S,
    ESS_N_K_E,
    ESS_OFFSET_K_E_DIVISOR,
    ESS_OFFSET_MIN_K_E,
    ESS_REL_FLOOR_OF_F_MAX,
    ESS_SIGN_POINTS,
    ESS_STROKE_FRACTION,
    ESS_T_FINAL_S,
    GRID_STROKE_FRACTION,
    X_E_OFFSET_OF_X_LIM1,
)

__all__ = ["EssSweep", "ess_formula", "ess_formula_printed", "ess_sweep"]


def ess_formula(params: Params, K_e, K_e_hat=None, F_r=None, x_e=None):
    """Steady-state force error of the ideal loop, Theorem 1's (34) in its corrected form [N].

    ``e_ss = K_t/(K_t + K_es) (F_r - K_es x_r + K_es x_e)`` with ``x_r = x_e + F_r/K_es_hat``
    (28), ``K_es = K_e K_s/(K_e + K_s)`` (29) and ``K_es_hat`` the same with ``K_e_hat``.

    Parameters
    ----------
    params : Params
        ``plant.K_s``, ``impedance.K_t``; defaults ``F_r = reference.F_max``, ``x_e =
        environment.x_e``.
    K_e : array_like
        True environment stiffness [N/m].
    K_e_hat : array_like, optional
        Stiffness the controller uses in (28) [N/m]; default ``K_e`` (exact, ``e_ss = 0``).
    F_r, x_e : float, optional
        Final reference force [N] and environment location [m].
    """
    K_e = np.asarray(K_e, float)
    K_e_hat = K_e if K_e_hat is None else np.asarray(K_e_hat, float)
    F_r = params.reference.F_max if F_r is None else float(F_r)
    x_e = params.environment.x_e if x_e is None else float(x_e)
    Ks, Kt = params.plant.K_s, params.impedance.K_t
    Kes = series_stiffness(K_e, Ks)
    x_r = x_e + F_r / series_stiffness(K_e_hat, Ks)
    return Kt / (Kt + Kes) * (F_r - Kes * x_r + Kes * x_e)


def ess_formula_printed(params: Params, K_e, K_e_hat=None, F_r=None, x_e=None):
    """The printed (34), ``K_t/(K_t + K_es) (F_r - K_es x_r - K_es x_e)`` [N] (same arguments)."""
    K_e = np.asarray(K_e, float)
    K_e_hat = K_e if K_e_hat is None else np.asarray(K_e_hat, float)
    F_r = params.reference.F_max if F_r is None else float(F_r)
    x_e = params.environment.x_e if x_e is None else float(x_e)
    Ks, Kt = params.plant.K_s, params.impedance.K_t
    Kes = series_stiffness(K_e, Ks)
    x_r = x_e + F_r / series_stiffness(K_e_hat, Ks)
    return Kt / (Kt + Kes) * (F_r - Kes * x_r - Kes * x_e)


@dataclass(frozen=True)
class EssSweep:
    """Simulated against predicted steady-state force error over ``K_e`` for several configurations.

    Attributes
    ----------
    controller : str
    mode : str
        ``"continuous"`` or ``"sampled dt=..."``.
    K_e : ndarray
        Environment stiffness [N/m].
    cases : dict
        ``label -> dict(K_e_hat, x_e, formula, printed, sim_abs, status, description)``:
        ``formula`` the corrected (34), ``printed`` the printed (34), ``sim_abs`` the simulator's
        mean ``|E|`` over the last second [N] (``simulate_batch``), ``status`` per run.
    signs : list of dict
        Signed mean ``E`` of single runs (:func:`simulate`) at a few ``K_e`` against the formula.
    rel_floor : float
        ``|e_ss|`` [N] below which the relative difference is not formed.
    dense : dict
        The formulas on a fine K_e grid (for plots): ``K_e``, ``wrong_estimate``,
        ``x_e_offset_corrected``, ``x_e_offset_printed`` [N].
    """

    controller: str
    mode: str
    t_final: float
    K_e: np.ndarray
    cases: dict
    signs: list
    rel_floor: float
    dense: dict = field(default_factory=dict)
    overrides: dict = field(default_factory=dict)

    def rows(self, label: str) -> list:
        c = self.cases[label]
        out = []
        for i, K in enumerate(c.get("K_e", self.K_e)):
            f = float(c["formula"][i])
            s = float(c["sim_abs"][i])
            rel = (s - abs(f)) / abs(f) if abs(f) >= self.rel_floor and c["status"][i] == 0 \
                else math.nan
            out.append({"case": label, "K_e": float(K), "K_e_hat": float(c["K_e_hat"][i]),
                        "x_e_m": float(c["x_e"]), "e_ss_formula_N": f,
                        "e_ss_printed_N": float(c["printed"][i]), "e_ss_sim_N": s,
                        "abs_diff_N": abs(s - abs(f)) if c["status"][i] == 0 else math.nan,
                        "rel_diff": rel, "status": int(c["status"][i])})
        return out

    def worst(self, label: str) -> dict:
        """Largest relative and absolute differences of one case (failed runs excluded)."""
        rows = self.rows(label)
        rel = [abs(r["rel_diff"]) for r in rows if math.isfinite(r["rel_diff"])]
        ab = [r["abs_diff_N"] for r in rows if math.isfinite(r["abs_diff_N"])]
        return {"max_abs_rel_diff": max(rel) if rel else math.nan,
                "max_abs_diff_N": max(ab) if ab else math.nan,
                "n_ok": sum(r["status"] == 0 for r in rows), "n": len(rows)}


def _grid_in_stroke(params: Params, K_e_hat, x_e, n, lo=ESS_K_E_MIN, hi=None,
                    frac=GRID_STROKE_FRACTION):
    """``n`` log-spaced K_e on [lo, hi] keeping the predicted steady ``|x_c| < frac x_lim1``."""
    hi = ESS_K_E_MAX_OF_K_E * params.environment.K_e if hi is None else hi
    cand = np.geomspace(lo, hi, ESS_K_E_CANDIDATES)
    Kh = cand if K_e_hat is None else np.full_like(cand, K_e_hat)
    e = ess_formula(params, cand, Kh, x_e=x_e)
    xc = x_e + params.reference.F_max / series_stiffness(Kh, params.plant.K_s) + e / params.impedance.K_t
    ok = np.abs(xc) < frac * params.plant.x_lim1
    if not ok.any():
        raise ValueError("no K_e keeps the steady piston position inside half the stroke")
    return np.geomspace(cand[ok][0], hi, n)


def ess_sweep(params: Params, controller: str = "C1", *, continuous: bool = True,
              dt: float | None = None, substeps: int | None = None, n: int = ESS_N_K_E,
              t_final: float = ESS_T_FINAL_S, K_e_hat: float | None = None,
              x_e_offset: float | None = None, residual_cases: bool = True,
              sign_points: int = ESS_SIGN_POINTS, extra_modes: dict | None = None,
              stroke_fraction: float = ESS_STROKE_FRACTION, **overrides) -> EssSweep:
    """Steady-state error of the simulator against (34) over a ``K_e`` sweep.

    Parameters
    ----------
    controller : {"C1", "C2", "C4"}
    continuous, dt, substeps
        Control mode (C1 with the paper's gains needs continuous control or a short ``dt``).
    n : int
        Number of K_e values (log-spaced, chosen so the steady piston position stays inside half
        the stroke).
    t_final : float
        Run length [s]; the error is the mean ``|E|`` over the last second.
    K_e_hat : float, optional
        The frozen, wrong estimate used in (28) [N/m]; default ``adaptation.K_e_hat0``.
    x_e_offset : float, optional
        Environment location of the ``x_e != 0`` case [m]; default ``0.2 x_lim1``.
    residual_cases : bool
        Also run the wrong-estimate case with d1 off, and with d1 off and the controller's bulk
        modulus equal to the plant's.
    extra_modes : dict, optional
        ``label -> dict(continuous=, dt=, substeps=)``: the wrong-estimate case again in other
        control modes (e.g. sampled at 1 kHz, or at a shorter period), to show what sampling does.
    stroke_fraction : float
        The grid keeps the predicted steady ``|x_c|`` below this fraction of ``x_lim1``.
    **overrides
        Passed to every run (``D_p``, ``beta_p`` ...).

    Notes
    -----
    The wrong estimate is frozen by running the ``adaptive`` scenario with zero adaptation gains
    (``gain_K = gain_B = 0`` per run), so that ``simulate_batch`` does not reset the estimate to
    the true ``K_e``.
    """
    from ..sim import simulate_batch

    Kh = params.adaptation.K_e_hat0 if K_e_hat is None else float(K_e_hat)
    x_e0 = params.environment.x_e
    K = _grid_in_stroke(params, Kh, x_e0, n, frac=stroke_fraction)
    kw = dict(continuous=continuous, dt=dt, substeps=substeps, t_final=t_final, **overrides)
    zeros = np.zeros(n)
    cases = {}

    def wrong(label, desc, **ov):
        kk = {**kw, **ov}
        b = simulate_batch(params, controller, "adaptive",
                           values={"K_e": K, "gain_K": zeros, "gain_B": zeros},
                           K_e_hat0=Kh, B_e_hat0=params.environment.B_e, **kk)
        cases[label] = {"K_e_hat": np.full(n, Kh), "x_e": x_e0,
                        "formula": ess_formula(params, K, Kh),
                        "printed": ess_formula_printed(params, K, Kh),
                        "sim_abs": b.metrics["mean_abs_E_last_s"], "status": b.status,
                        "description": desc}

    wrong("wrong_estimate", f"K_e_hat frozen at {Kh:g} N/m; the paper's plant (d1 on, plant "
          f"beta_e {params.plant.beta_e:g} Pa, controller {params.controller.beta_e:g} Pa)")
    if residual_cases:
        wrong("wrong_estimate_no_d1", "as wrong_estimate with d1 (39) off", d1_on=False)
        wrong("wrong_estimate_no_d1_matched_beta", "as wrong_estimate_no_d1 with the "
              "controller's bulk modulus equal to the plant's", d1_on=False,
              beta_c=params.plant.beta_e)
    for lab, mode_kw in (extra_modes or {}).items():
        m = dict(mode_kw)
        desc = ("as wrong_estimate, " + ("continuous control" if m.get("continuous") else
                f"sampled at dt = {m.get('dt') or params.run.dt:g} s (ZOH), "
                f"{m.get('substeps') or params.run.substeps} RK4 steps per period"))
        wrong(lab, desc, **m)
    b = simulate_batch(params, controller, "known", values={"K_e": K}, **kw)
    cases["exact"] = {"K_e_hat": K.copy(), "x_e": x_e0, "formula": ess_formula(params, K),
                      "printed": ess_formula_printed(params, K),
                      "sim_abs": b.metrics["mean_abs_E_last_s"], "status": b.status,
                      "description": "K_e_hat = K_e (known environment): (34) predicts 0"}
    xo = X_E_OFFSET_OF_X_LIM1 * params.plant.x_lim1 if x_e_offset is None else float(x_e_offset)
    p_off = params.replace("environment", x_e=xo)
    K_off = _grid_in_stroke(p_off, None, xo, max(ESS_OFFSET_MIN_K_E, n // ESS_OFFSET_K_E_DIVISOR),
                            hi=K[-1], frac=stroke_fraction)
    b = simulate_batch(p_off, controller, "known", values={"K_e": K_off}, d1_on=False,
                       x0=(xo, xo, 0.0, 0.0, 0.0), **kw)
    cases["x_e_offset"] = {"K_e_hat": K_off.copy(), "x_e": xo, "K_e": K_off,
                           "formula": ess_formula(p_off, K_off),
                           "printed": ess_formula_printed(p_off, K_off),
                           "sim_abs": b.metrics["mean_abs_E_last_s"], "status": b.status,
                           "description": f"x_e = {xo:g} m, K_e known, d1 off: the corrected "
                                          "(34) predicts 0, the printed one -2 K_es x_e "
                                          "K_t/(K_t+K_es)"}
    signs = []
    from ..model.reference import force_reference
    from ..sim import scenario_setup

    for i in np.unique(np.linspace(0, n - 1, sign_points).round().astype(int)):
        # the same frozen-estimate run through this module's loop (identical to simulate()),
        # which logs the signed E that the batch metrics reduce to mean |E|
        P, X0 = scenario_setup(params, "adaptive", K_e=float(K[i]), K_e_hat0=Kh,
                               B_e_hat0=params.environment.B_e, **overrides)
        P[idx("gain_K")] = 0.0
        P[idx("gain_B")] = 0.0
        ts, logs, S = run_logged(params, controller, P, X0, kind=REF_PAPER, rp=np.zeros(4),
                                 t_final=t_final, continuous=continuous, dt=dt,
                                 substeps=substeps)
        t, Fs = ts[0], logs[0][:, 0]
        E = force_reference(t, params.reference, order=0)[0] - Fs
        last = t >= t[-1] - ESS_LAST_WINDOW_S - 1e-12
        signs.append({"K_e": float(K[i]),
                      "e_ss_formula_N": float(cases["wrong_estimate"]["formula"][i]),
                      "mean_E_sim_N": float(np.mean(E[last])) if S[0] == 0 else math.nan,
                      "mean_abs_E_sim_N": float(np.mean(np.abs(E[last]))) if S[0] == 0
                      else math.nan,
                      "batch_mean_abs_E_N": float(cases["wrong_estimate"]["sim_abs"][i]),
                      "max_abs_x_cyl_minus_x_c_m": float(np.max(np.abs(logs[0][:, 1]
                                                                       - logs[0][:, 2]))),
                      "max_abs_x_c_m": float(np.max(np.abs(logs[0][:, 2])))})
    mode = "continuous" if continuous else f"sampled dt={dt or params.run.dt:g} s"
    Kd = np.geomspace(min(K[0], K_off[0]), K[-1], DENSE_N_K_E)
    dense = {"K_e": Kd, "wrong_estimate": ess_formula(params, Kd, Kh),
             "x_e_offset_corrected": ess_formula(p_off, Kd),
             "x_e_offset_printed": ess_formula_printed(p_off, Kd)}
    return EssSweep(controller, mode, t_final, K, cases, signs,
                    ESS_REL_FLOOR_OF_F_MAX * params.reference.F_max,
                    dense, {k: float(v) for k, v in overrides.items()})
