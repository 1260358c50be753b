"""One closed-loop run or a batch of runs of the nonlinear actuator under C1-C4 (compiled kernels)."""

from __future__ import annotations

import math
import os

import numpy as np

from ..model.layout import CTRL_STATE_NAMES, NC, NP, P_NAMES, check_slot, idx
from ..params import MAX_PLANT_STEPS, Params
from . import kernel as _k
from . import kernel_soa as _ks
from .results import AUG_STATE_NAMES, BatchResult, SimulationError, SimulationResult
from .scenarios import _ctrl_id, scenario_setup
from .stability import (
    _rk4_message,
    rk4_stability,
    settling_time,
)

__all__ = ["run_custom", "simulate", "simulate_batch", "stiffness_trace"]


def _fail_message(status: int, fail: np.ndarray, controller: str, scenario: str, P) -> str:
    t = fail[0]
    st = ", ".join(f"{n}={v:.6g}" for n, v in zip(AUG_STATE_NAMES, fail[1:]))
    what = _k.STATUS_MESSAGES[status]
    lim = ""
    if status == 1:
        x = fail[1 + 1]
        V1 = P[idx("V_A0")] + P[idx("A1")] * x
        V2 = P[idx("V_B0")] - P[idx("A2")] * x
        lim = (f" (x_lim1 = {P[idx('x_lim1')]:.4g} m; chamber volumes V1 = {V1:.4g} m^3, "
               f"V2 = {V2:.4g} m^3 at the limit of (7))")
    elif status == 2:
        lim = f" (x_lim2 = {P[idx('x_lim2')]:.4g} m)"
    elif status == 4:
        lim = f" (F_div = {P[idx('F_div')]:.4g} N)"
    return f"{controller}/{scenario}: {what}{lim} at t = {t:.6g} s; state: {st}"


def _real(name: str, value, *, whole: bool = False) -> float:
    """``value`` as a float (``whole``: an int), else a ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a number; got {type(value).__name__} {value!r}")
    v = float(value)
    if whole and not (math.isfinite(v) and v == int(v)):
        raise ValueError(f"{name} must be a whole number >= 1; got {value!r}")
    return int(v) if whole else v


def _step(params: Params, dt, substeps) -> tuple[float, int]:
    """``(dt, substeps)`` of a run, defaults from ``params.run``, checked: a finite control
    period ``dt > 0`` [s] and a whole number of RK4 substeps ``>= 1`` (ValueError naming them)."""
    dt = params.run.dt if dt is None else _real("dt", dt)
    substeps = params.run.substeps if substeps is None else _real("substeps", substeps,
                                                                    whole=True)
    if not (0 < dt < math.inf and substeps >= 1):
        raise ValueError(f"need finite dt > 0 s and substeps >= 1; got dt={dt!r}, "
                         f"substeps={substeps!r}")
    if substeps > MAX_PLANT_STEPS:
        raise ValueError(f"substeps = {substeps:.3g} plant steps per control period; at most "
                         f"{MAX_PLANT_STEPS:.0e} plant steps in all")
    return dt, substeps


def _run_grid(params: Params, dt, t_final, substeps) -> tuple[float, float, int, int]:
    """``(dt, t_final, substeps, n)`` of a run, defaults from ``params.run``, checked.

    The bound of a parameter file applies: at least one control period, at most
    :data:`~hsea_analysis.params.MAX_PLANT_STEPS` plant steps (a longer run would fill the
    memory with its log or not end).

    Raises
    ------
    ValueError
        Naming the argument, what was expected and what was found.
    """
    dt, substeps = _step(params, dt, substeps)
    t_final = params.run.t_final if t_final is None else _real("t_final", t_final)
    if not 0 < t_final < math.inf:
        raise ValueError(f"need finite dt > 0 s, finite t_final > 0 s and substeps >= 1; got "
                         f"dt={dt!r}, t_final={t_final!r}, substeps={substeps!r}")
    if t_final < dt:
        raise ValueError(f"t_final = {t_final:g} s is shorter than one control period "
                         f"dt = {dt:g} s")
    n = int(round(t_final / dt))
    if n * substeps > MAX_PLANT_STEPS:
        raise ValueError(f"t_final / dt * substeps = {t_final:g} s / {dt:g} s * {substeps} = "
                         f"{n * substeps:.3g} plant steps; at most {MAX_PLANT_STEPS:.0e} (as "
                         "for a parameter file: shorten t_final, raise dt or lower substeps)")
    return dt, t_final, substeps, n


def stiffness_trace(T, P) -> np.ndarray:
    """The environment stiffness of :func:`hsea_analysis.model.plant.stiffness` at the times
    ``T`` [N/m]: a step at ``t_switch``, or (``K_e_ramp > 0``) the linear ramp, as
    ``np.interp`` between its two corners."""
    T = np.asarray(T, dtype=float)
    K0, K1, ts, ramp = (P[idx(k)] for k in ("K_e", "K_e_final", "t_switch", "K_e_ramp"))
    if ramp > 0.0:
        return np.interp(T, [ts, ts + ramp], [K0, K1])
    return np.where(T >= ts, K1, K0)


def simulate(params: Params, controller: str = "C1", scenario: str = "rigid", *,
             continuous: bool = False, dt: float | None = None, t_final: float | None = None,
             substeps: int | None = None, on_failure: str = "raise",
             settle_band: float | None = None, **overrides) -> SimulationResult:
    """Simulate one closed loop.

    Parameters
    ----------
    params : Params
        Parameter set.
    controller : {"C1", "C2", "C3", "C4"}
        Control law (section 4.1.1).
    scenario : str
        See :func:`scenario_setup`.
    continuous : bool
        Evaluate the law at every RK4 stage instead of sampling it with a zero-order hold.
    dt, t_final : float, optional
        Control period and run length [s]; default ``params.run``.
    substeps : int, optional
        RK4 steps per control period; default ``params.run.substeps``.
    on_failure : {"raise", "flag"}
        Raise :class:`SimulationError` on an end-stop, NaN or divergence, or return the partial
        result with ``failed=True``.
    settle_band : float, optional
        Band for the settling time [N]; default 1 % of ``reference.F_max``.
    **overrides
        Passed to :func:`scenario_setup`.

    Returns
    -------
    SimulationResult
    """
    if on_failure not in ("raise", "flag"):
        raise ValueError(f"on_failure must be 'raise' or 'flag'; got {on_failure!r}")
    ctrl = _ctrl_id(controller)
    dt, t_final, substeps, n = _run_grid(params, dt, t_final, substeps)
    if settle_band is not None and not 0 < _real("settle_band", settle_band) < math.inf:
        raise ValueError(f"settle_band must be a finite band > 0 N; got {settle_band!r}")
    P, X0 = scenario_setup(params, scenario, **overrides)
    rk = rk4_stability(P, X0, dt, substeps, t_final)
    T = np.empty(n + 1)
    XL = np.full((n + 1, 5 + NC), np.nan)
    WL = np.full(n + 1, np.nan)
    M = np.empty(_k.N_METRICS)
    fail = np.full(1 + 5 + NC, np.nan)
    # fresh writeable arrays: a read-only one (a broadcast view) is another signature of the
    # kernel, compiled again
    P, X0 = np.array(P, float, order="C"), np.array(X0, float, order="C")
    status, k_end = _k.run(ctrl, P, X0, dt, n, substeps, bool(continuous), T, XL, WL, M, fail)
    m = k_end + 1
    T, XL, WL = T[:m], XL[:m], WL[:m]
    x, c = XL[:, :5], XL[:, 5:]
    K_s = P[idx("K_s")]
    from ..model.reference import force_reference

    F_r = force_reference(T, params.reference, order=0)[0]
    K_e_t = stiffness_trace(T, P)
    F_s = K_s * (x[:, 1] - x[:, 0])
    F_e = K_e_t * (x[:, 0] - P[idx("x_e")]) + P[idx("B_e")] * x[:, 2]
    E = F_r - F_s
    E_contact = F_r - F_e
    failed = status != 0
    message = _fail_message(status, fail, controller, scenario, P) if failed else "ok"
    t_failed = float(fail[0]) if failed else math.nan
    if not rk["ok"]:
        # the end-stop / divergence the kernel reports is then a numerical artefact
        then = (f"(the kernel then reported: {message.split(': ', 1)[1]})" if failed
                else "(the run completed, its trace is invalid)")
        message = (f"{controller}/{scenario}: {_rk4_message(rk, dt)}; the integration is not a "
                   f"solution of (8) {then}")
        failed, t_failed = True, (t_failed if failed else 0.0)
    band = 0.01 * params.reference.F_max if settle_band is None else float(settle_band)
    t_ramp_end = params.reference.t_start + params.reference.t_rise
    metrics = {
        "rms_force_error_N": float(M[0]),
        "max_force_error_N": float(M[1]),
        "steady_state_error_N": float(M[2]) if not failed else math.nan,
        "settling_time_s": settling_time(T, E, band, t_ramp_end) if not failed else math.nan,
        "settle_band_N": band,
        "x_p_min_m": float(M[5]),
        "x_p_max_m": float(M[6]),
        "max_abs_w_p_rad_s": float(M[7]),
        "K_e_hat_final": float(M[3]),
        "B_e_hat_final": float(M[4]),
        # the contact-force error F_r - F_e, same definitions (issue 12)
        "rms_contact_force_error_N": float(M[8]),
        "max_contact_force_error_N": float(M[9]),
        "steady_state_contact_force_error_N": float(M[10]) if not failed else math.nan,
        "settling_time_contact_s": (settling_time(T, E_contact, band, t_ramp_end)
                                    if not failed else math.nan),
    }
    res = SimulationResult(
        controller=controller, scenario=scenario, t=T, x=x, c=c, w_p=WL, F_r=F_r, F_s=F_s,
        F_e=F_e, E=E, E_contact=E_contact, K_e=K_e_t, failed=failed, message=message,
        metrics=metrics,
        options=dict(continuous=bool(continuous), dt=dt, t_final=t_final, substeps=substeps,
                     P=dict(zip(P_NAMES, P.tolist())), rk4=rk, kernel_status=int(status)),
        t_failed_s=t_failed)
    if failed and on_failure == "raise":
        raise SimulationError(message + _failure_hint(status, continuous, dt, rk["ok"]), res)
    return res


def _failure_hint(status: int, continuous: bool, dt: float, rk_ok: bool) -> str:
    """What to try next when a run raised (appended to the message of :class:`SimulationError`)."""
    if not rk_ok:
        return ""
    hint = ("\n  (pass on_failure='flag' to get the partial run instead of this error)")
    if not continuous and status in (3, 4):  # non-finite state, divergence
        hint = (f"\n  The law was sampled with a zero-order hold at dt = {dt:.3g} s; a loop "
                f"designed in continuous time (as the paper's DRC gains (36) are) can diverge "
                f"at that rate. Try simulate(..., continuous=True) for the continuous law, a "
                f"smaller dt (e.g. dt={dt / 5:.3g}), or smaller gains (params.replace('drc', "
                f"k2=...)); the report's simulation and frequency sections give the stable "
                f"ranges." + hint)
    return hint


def simulate_batch(params: Params, controller: str = "C1", scenario: str = "adaptive", *,
                   values: dict | None = None, continuous: bool = False,
                   dt: float | None = None, t_final: float | None = None,
                   substeps: int | None = None, **overrides) -> BatchResult:
    """Run one controller/scenario over many parameter sets in parallel (numba ``prange``).

    Parameters
    ----------
    values : dict of str -> array_like
        Per-run values of packed-parameter slots (names of ``_layout.P_NAMES``, e.g.
        ``{"K_e": np.logspace(3, 5, 1000)}``); all arrays must have the same length.  Setting
        ``K_e`` in a scenario without estimation also sets the (known) estimate.
    Other parameters as :func:`simulate`.

    Returns
    -------
    BatchResult
        Failed runs are reported in ``status`` (never dropped).
    """
    if not values:
        raise ValueError("values must map at least one parameter slot to an array of run values")
    ctrl = _ctrl_id(controller)
    dt, t_final, substeps, n = _run_grid(params, dt, t_final, substeps)
    P, X0 = scenario_setup(params, scenario, **overrides)
    arrays = {k: np.asarray(v, dtype=float).ravel() for k, v in values.items()}
    lens = {len(a) for a in arrays.values()}
    if len(lens) != 1:
        raise ValueError(f"all value arrays must have the same length; got {sorted(lens)}")
    nrun = lens.pop()
    if nrun == 0:
        raise ValueError("values must give at least one run; got empty arrays")
    for k, a in arrays.items():
        idx(k)  # an unknown slot is named first
        check_slot(k, a)  # pack's rules: the compiled loop divides by some of them
    Ps = np.tile(P, (nrun, 1))
    X0s = np.tile(X0, (nrun, 1))
    adapt = P[idx("adapt")] != 0.0
    for k, a in arrays.items():
        Ps[:, idx(k)] = a
        if k == "K_e" and not adapt:
            Ps[:, idx("K_e_final")] = a
            X0s[:, 5 + CTRL_STATE_NAMES.index("K_e_hat")] = a
        if k == "B_e" and not adapt:
            X0s[:, 5 + CTRL_STATE_NAMES.index("B_e_hat")] = a
    M = np.empty((nrun, _k.N_METRICS))
    S = np.zeros(nrun, dtype=np.int64)
    FAIL = np.full((nrun, 1 + 5 + NC), np.nan)
    same = [idx(k) for k in ("d1_a", "d1_b", "d1_c", "d1_t0", "d1_omega", "d1_on", "F_max",
                             "t_start", "t_rise", "ref_kind", "ref_F0", "ref_a", "ref_w_or_t0",
                             "ref_T", "form_p")]
    soa = (not continuous and P[idx("form_p")] == 0.0
           and bool(np.all(Ps[:, same] == Ps[0, same])))
    if soa:
        import numba

        nb = max(1, min(numba.get_num_threads(), nrun))
        _ks.batch_soa(ctrl, Ps, X0s, dt, n, substeps, nb, M, S, FAIL)
    else:
        _k.batch(ctrl, Ps, X0s, dt, n, substeps, bool(continuous), M, S, FAIL)
    metrics = {name: M[:, i].copy() for i, name in enumerate(_k.METRIC_NAMES)}
    return BatchResult(controller=controller, scenario=scenario, values=arrays, metrics=metrics,
                       status=S, fail_time=FAIL[:, 0])


def _physical_memory() -> float:
    """This machine's physical memory [bytes] (inf where the OS does not say)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return math.inf


def run_custom(params: Params, controller: str, Ps, X0s, *, t_final, continuous: bool,
               dt: float | None = None, substeps: int | None = None):
    """Runs from given packed parameters and initial states, each with its own length.

    Each row of ``Ps`` carries its own reference (:func:`hsea_analysis.model.reference.
    set_reference`: a sine, a septic step or the paper's ramp) and disturbance; the runs share
    the compiled loop of :func:`simulate` (:func:`hsea_analysis.sim.kernel.batch_log`).

    Parameters
    ----------
    params : Params
        Supplies the default ``run.dt`` and ``run.substeps``.
    controller : {"C1", "C2", "C3", "C4"}
    Ps : array_like, shape (m, NP) or (NP,)
        Packed parameters per run (:mod:`hsea_analysis.model.layout`).
    X0s : array_like, shape (m, 5 + NC) or (5 + NC,)
        Initial augmented states (broadcast over the runs).
    t_final : float or array_like, shape (m,)
        Run lengths [s].
    continuous : bool
        Continuous control instead of the zero-order hold at ``dt``.

    Returns
    -------
    t : list of ndarray
        Sample times per run [s].
    X : list of ndarray, shape (n_j + 1, 5 + NC)
        Augmented states at the samples (NaN after a failure).
    status : ndarray of int
        0 for success, else an index into :data:`hsea_analysis.sim.kernel.STATUS_MESSAGES`.
    """
    ctrl = _ctrl_id(controller)
    dt, substeps = _step(params, dt, substeps)
    Ps = np.array(Ps, float, order="C", ndmin=2)
    if Ps.ndim != 2 or Ps.shape[1] != NP:
        raise ValueError(f"Ps must have shape (m, {NP}) or ({NP},) (the packed parameters of "
                         f"hsea_analysis.model.layout.pack); got shape {Ps.shape}")
    m = Ps.shape[0]
    X0s = np.array(np.broadcast_to(np.asarray(X0s, float), (m, 5 + NC)), order="C")  # writeable
    tf = np.broadcast_to(np.asarray(t_final, float), (m,))
    if np.any(~((tf > 0) & (tf < math.inf))):
        raise ValueError(f"t_final must be finite and > 0 s; got {tf}")
    if np.any(tf < dt):
        raise ValueError(f"t_final must be at least one control period dt = {dt:g} s; got "
                         f"{tf.min():g} s")
    periods = float(np.round(float(tf.max()) / dt))  # a float: t_final / dt may be inf
    need = m * (periods + 1) * (5 + NC + 2) * 8.0  # the logs T, XL and WL [bytes]
    if not need <= _physical_memory():
        raise ValueError(
            f"the logs of {m} run(s) of up to t_final / dt = {float(tf.max()):g} s / {dt:g} s "
            f"= {periods:.3g} control periods need {need / 2**30:.3g} GiB; this machine has "
            f"{_physical_memory() / 2**30:.3g} GiB (shorten t_final or raise dt)")
    nmax = int(periods) + 1
    ns = np.round(tf / dt).astype(np.int64)
    # the loop logs the samples 0..k_end of each run and never reads the logs; only T is
    # filled beforehand (it is 12x smaller than XL): its NaNs tell how far a failed run logged
    T = np.full((m, nmax), np.nan)
    XL = np.empty((m, nmax, 5 + NC))
    WL = np.empty((m, nmax))
    M = np.empty((m, _k.N_METRICS))
    S = np.zeros(m, np.int64)
    FAIL = np.full((m, 1 + 5 + NC), np.nan)
    _k.batch_log(ctrl, Ps, X0s, dt, ns, substeps, bool(continuous), T, XL, WL, M, S, FAIL)
    for j in np.flatnonzero(S):
        XL[j, int(np.count_nonzero(~np.isnan(T[j]))):] = np.nan
    ts = [np.arange(n + 1) * dt for n in ns]
    return ts, [XL[j, :n + 1] for j, n in enumerate(ns)], S
