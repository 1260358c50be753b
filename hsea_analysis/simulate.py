"""Closed-loop time simulation of the HSEA under C1-C4 -> labelled results; no plotting.

The plant (8) is integrated by classical RK4 with ``run.substeps`` steps per control period
``run.dt``; the control law is sampled at ``t_k = k dt`` and held (zero-order hold), or evaluated
continuously (``continuous=True``).  The compiled core is :mod:`hsea_analysis._sim_kernel`.

A run that reaches a stroke end-stop (6)/(7), produces a non-finite state or lets ``|F_1|`` exceed
``F_div`` stops there and raises :class:`SimulationError` (or, with ``on_failure="flag"``, returns a
result with ``failed=True`` and the same message): nothing is clipped silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import _sim_kernel as _k
from .controllers import CONTROLLERS
from .controllers._layout import CTRL_STATE_NAMES, NC, P_NAMES, idx, pack
from .params import Params
from .plant import STATE_NAMES, STATE_UNITS

__all__ = [
    "SCENARIOS",
    "SimulationError",
    "SimulationResult",
    "BatchResult",
    "scenario_setup",
    "simulate",
    "simulate_batch",
    "settling_time",
    "reference_run",
    "convergence_study",
    "MODES",
    "SimulationAnalysis",
    "analyse",
    "rk4_stability",
    "WORKS_SS_FRACTION",
]

#: A run "works" (sweeps, :mod:`hsea_analysis.simulate_checks`): it completes and the mean ``|E|``
#: over the last second is below this fraction of ``reference.F_max``.
WORKS_SS_FRACTION = 0.05
#: RK4 is stable for a mode ``lambda`` iff ``|R(h lambda)| <= 1``,
#: ``R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``; the real-axis limit is ``h |lambda| = 2.785``.
_RK4_REAL_LIMIT = 2.785

SCENARIOS = ("rigid", "adaptive", "variable", "known")
AUG_STATE_NAMES = STATE_NAMES + CTRL_STATE_NAMES


class SimulationError(RuntimeError):
    """A run hit an end-stop, went non-finite or diverged; the message gives time and state."""

    def __init__(self, message: str, result: "SimulationResult | None" = None):
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run, sampled at the control instants.

    Attributes
    ----------
    controller, scenario : str
        ``"C1"``-``"C4"``; ``"rigid"``, ``"adaptive"``, ``"variable"`` or ``"known"``.
    t : ndarray, shape (n,)
        Sample times [s].
    x : ndarray, shape (n, 5)
        Plant state, columns :data:`hsea_analysis.plant.STATE_NAMES`.
    c : ndarray, shape (n, 5)
        Controller state, columns ``CTRL_STATE_NAMES`` (``x_p, v_p, integral, K_e_hat, B_e_hat``).
    w_p : ndarray, shape (n,)
        Pump speed command [rad/s] (held over the following period).
    F_r, F_s, F_e, E : ndarray
        Reference, spring and contact force and ``E = F_r - F_s`` [N].
    K_e : ndarray
        True environment stiffness [N/m] (steps in the variable case).
    failed : bool
        ``True`` if the run stopped early, or if the plant step ``dt / substeps`` is outside the
        RK4 stability region for the fastest plant mode (:func:`rk4_stability`; the trace is then
        not a solution of (8)); ``message`` says why, when and in which state.
    metrics : dict
        ``rms_force_error_N``, ``max_force_error_N``, ``steady_state_error_N`` (mean ``|E|`` over
        the last second), ``settling_time_s``, ``x_p_min_m``, ``x_p_max_m``, ``max_abs_w_p_rad_s``,
        ``K_e_hat_final``, ``B_e_hat_final``.
    """

    controller: str
    scenario: str
    t: np.ndarray
    x: np.ndarray
    c: np.ndarray
    w_p: np.ndarray
    F_r: np.ndarray
    F_s: np.ndarray
    F_e: np.ndarray
    E: np.ndarray
    K_e: np.ndarray
    failed: bool
    message: str
    metrics: dict
    state_names: tuple = STATE_NAMES
    state_units: tuple = STATE_UNITS
    ctrl_state_names: tuple = CTRL_STATE_NAMES
    options: dict = field(default_factory=dict)
    t_failed_s: float = math.nan
    """Time the run stopped [s] (``nan`` if it did not fail; 0 for an RK4-unstable step)."""

    @property
    def x_p(self) -> np.ndarray:
        """Impedance position perturbation ``x_p`` [m]."""
        return self.c[:, CTRL_STATE_NAMES.index("x_p")]

    @property
    def K_e_hat(self) -> np.ndarray:
        """Stiffness estimate [N/m]."""
        return self.c[:, CTRL_STATE_NAMES.index("K_e_hat")]

    @property
    def B_e_hat(self) -> np.ndarray:
        """Damping estimate [N s/m]."""
        return self.c[:, CTRL_STATE_NAMES.index("B_e_hat")]

    def state(self, name: str) -> np.ndarray:
        """Plant or controller state column by name."""
        if name in STATE_NAMES:
            return self.x[:, STATE_NAMES.index(name)]
        if name in CTRL_STATE_NAMES:
            return self.c[:, CTRL_STATE_NAMES.index(name)]
        raise ValueError(f"unknown state {name!r}; expected one of {AUG_STATE_NAMES}")


@dataclass(frozen=True)
class BatchResult:
    """Metrics of many runs of one controller and scenario over parameter sets.

    ``metrics[name]`` is an array over runs (names of :data:`_sim_kernel.METRIC_NAMES`);
    ``status`` 0 is success, other codes index :data:`_sim_kernel.STATUS_MESSAGES`.
    """

    controller: str
    scenario: str
    values: dict
    metrics: dict
    status: np.ndarray
    fail_time: np.ndarray

    @property
    def failed(self) -> np.ndarray:
        return self.status != 0


def _ctrl_id(controller: str) -> int:
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}; got {controller!r}")
    return CONTROLLERS.index(controller) + 1


def scenario_setup(params: Params, scenario: str = "rigid", **overrides):
    """Packed parameters ``P`` and initial augmented state ``X0`` for a named scenario.

    Parameters
    ----------
    params : Params
        Parameter set.
    scenario : {"rigid", "adaptive", "variable", "known"}
        ``rigid``: ``K_e_rigid``, ``B_e_rigid``, estimates fixed at the true values (section 4.2).
        ``adaptive``: ``K_e``, ``B_e``, estimator (22) from ``K_e_hat0``, ``B_e_hat0`` (Figs. 7-8).
        ``variable``: as adaptive with ``K_e -> K_e_final`` at ``t_switch`` (Figs. 9-10).
        ``known``: ``K_e``, ``B_e`` known exactly, no estimation (for comparison with the
        linear analysis).
    **overrides
        Passed to :func:`hsea_analysis.controllers._layout.pack` (``K_e``, ``B_e``, ``form``,
        ``d1_on``, ``drc_variant``, ``drc_robust``, ``beta_p``, ``beta_c``, ``D_p``, ``F_div``)
        plus ``K_e_hat0``, ``B_e_hat0`` and ``x0`` (initial plant state).

    Returns
    -------
    P : ndarray
    X0 : ndarray, shape (10,)
    """
    if scenario not in SCENARIOS:
        raise ValueError(f"scenario must be one of {SCENARIOS}; got {scenario!r}")
    env, ad = params.environment, params.adaptation
    ov = dict(overrides)
    K_hat0 = ov.pop("K_e_hat0", None)
    B_hat0 = ov.pop("B_e_hat0", None)
    x0 = ov.pop("x0", None)
    if scenario == "rigid":
        kw = dict(K_e=env.K_e_rigid, B_e=env.B_e_rigid, adapt=False)
    elif scenario == "known":
        kw = dict(K_e=env.K_e, B_e=env.B_e, adapt=False)
    elif scenario == "adaptive":
        kw = dict(K_e=env.K_e, B_e=env.B_e, adapt=True)
    else:
        kw = dict(K_e=env.K_e, B_e=env.B_e, adapt=True, K_e_final=env.K_e_final,
                  t_switch=env.t_switch)
    kw.update(ov)
    P = pack(params, **kw)
    if K_hat0 is None:
        K_hat0 = ad.K_e_hat0 if kw["adapt"] else P[idx("K_e")]
    if B_hat0 is None:
        B_hat0 = ad.B_e_hat0 if kw["adapt"] else P[idx("B_e")]
    X0 = np.zeros(5 + NC)
    if x0 is not None:
        X0[:5] = np.asarray(x0, dtype=float)
    X0[5 + CTRL_STATE_NAMES.index("K_e_hat")] = K_hat0
    X0[5 + CTRL_STATE_NAMES.index("B_e_hat")] = B_hat0
    return P, X0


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
    dt = params.run.dt if dt is None else float(dt)
    t_final = params.run.t_final if t_final is None else float(t_final)
    substeps = params.run.substeps if substeps is None else int(substeps)
    if not dt > 0 or not t_final > 0 or substeps < 1:
        raise ValueError(f"need dt > 0 s, t_final > 0 s and substeps >= 1; got dt={dt!r}, "
                         f"t_final={t_final!r}, substeps={substeps!r}")
    n = int(round(t_final / dt))
    P, X0 = scenario_setup(params, scenario, **overrides)
    rk = rk4_stability(P, X0, dt, substeps, t_final)
    T = np.empty(n + 1)
    XL = np.full((n + 1, 5 + NC), np.nan)
    WL = np.full(n + 1, np.nan)
    M = np.empty(_k.N_METRICS)
    fail = np.full(1 + 5 + NC, np.nan)
    status, k_end = _k.run(ctrl, P, X0, dt, n, substeps, bool(continuous), T, XL, WL, M, fail)
    m = k_end + 1
    T, XL, WL = T[:m], XL[:m], WL[:m]
    x, c = XL[:, :5], XL[:, 5:]
    K_s = P[idx("K_s")]
    from .reference import force_reference

    F_r = force_reference(T, params.reference, order=0)[0]
    K_e_t = np.where(T >= P[idx("t_switch")], P[idx("K_e_final")], P[idx("K_e")])
    F_s = K_s * (x[:, 1] - x[:, 0])
    F_e = K_e_t * (x[:, 0] - P[idx("x_e")]) + P[idx("B_e")] * x[:, 2]
    E = F_r - F_s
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
    }
    res = SimulationResult(
        controller=controller, scenario=scenario, t=T, x=x, c=c, w_p=WL, F_r=F_r, F_s=F_s,
        F_e=F_e, E=E, K_e=K_e_t, failed=failed, message=message, metrics=metrics,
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
    dt = params.run.dt if dt is None else float(dt)
    t_final = params.run.t_final if t_final is None else float(t_final)
    substeps = params.run.substeps if substeps is None else int(substeps)
    n = int(round(t_final / dt))
    P, X0 = scenario_setup(params, scenario, **overrides)
    arrays = {k: np.asarray(v, dtype=float).ravel() for k, v in values.items()}
    lens = {len(a) for a in arrays.values()}
    if len(lens) != 1:
        raise ValueError(f"all value arrays must have the same length; got {sorted(lens)}")
    nrun = lens.pop()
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
                             "t_start", "t_rise", "form_p")]
    soa = (not continuous and P[idx("form_p")] == 0.0
           and bool(np.all(Ps[:, same] == Ps[0, same])))
    if soa:
        import numba

        nb = max(1, min(numba.get_num_threads(), nrun))
        _k.batch_soa(ctrl, Ps, X0s, dt, n, substeps, nb, M, S, FAIL)
    else:
        _k.batch(ctrl, Ps, X0s, dt, n, substeps, bool(continuous), M, S, FAIL)
    metrics = {name: M[:, i].copy() for i, name in enumerate(_k.METRIC_NAMES)}
    return BatchResult(controller=controller, scenario=scenario, values=arrays, metrics=metrics,
                       status=S, fail_time=FAIL[:, 0])


def _python_plant(params: Params, P: np.ndarray):
    """The :mod:`hsea_analysis.plant` model equal to the packed ``P`` (for independent checks)."""
    import dataclasses

    from .plant import plant_model

    m = plant_model(params, K_e=P[idx("K_e")], B_e=P[idx("B_e")], beta_e=P[idx("beta_p")],
                    form="printed" if P[idx("form_p")] else "derived",
                    d1_on=bool(P[idx("d1_on")]))
    m = dataclasses.replace(m, D_p=float(P[idx("D_p")]))
    m_after = dataclasses.replace(m, K_e=float(P[idx("K_e_final")]))
    return m, m_after


def reference_run(params: Params, controller: str = "C1", scenario: str = "rigid", *,
                  t_final: float, dt: float | None = None, continuous: bool = False,
                  rtol: float = 1e-11, atol: float = 1e-13, method: str = "DOP853",
                  **overrides):
    """The same closed loop integrated by :func:`scipy.integrate.solve_ivp` (tight tolerances).

    The plant is :func:`hsea_analysis.plant.rhs` (an implementation independent of the compiled
    one); the law is the compiled one.  Sampled data: one ``solve_ivp`` call per control period
    with ``w_p`` held and the controller state advanced by the same forward-Euler update;
    continuous: one call on the augmented state.  Slow (Python); for tests and benchmarks.

    Returns
    -------
    t : ndarray, shape (n + 1,)
    X : ndarray, shape (n + 1, 10)
        Augmented state at the samples.
    """
    from scipy.integrate import solve_ivp

    from .plant import rhs as py_rhs

    ctrl = _ctrl_id(controller)
    dt = params.run.dt if dt is None else float(dt)
    n = int(round(t_final / dt))
    P, X0 = scenario_setup(params, scenario, **overrides)
    m0, m1 = _python_plant(params, P)
    t_sw = P[idx("t_switch")]
    r = np.empty(4)
    fe = np.empty(2)
    cdot = np.zeros(NC)

    def model(t):
        return m1 if t >= t_sw else m0

    T = np.arange(n + 1) * dt
    if continuous:
        def f(t, X):
            _k.reference(t, P, r)
            _k.measure(t, X[:5], P, fe)
            w = _k.control(ctrl, t, X[:5], X[5:], r, fe, P, cdot)
            return np.r_[py_rhs(t, X[:5], w, model(t)), cdot]
        sol = solve_ivp(f, (0.0, n * dt), X0, method=method, rtol=rtol, atol=atol, t_eval=T)
        return T, sol.y.T
    XL = np.empty((n + 1, 5 + NC))
    X = X0.copy()
    for k in range(n + 1):
        t = k * dt
        XL[k] = X
        if k == n:
            break
        _k.reference(t, P, r)
        _k.measure(t, X[:5], P, fe)
        w = _k.control(ctrl, t, X[:5], X[5:], r, fe, P, cdot)
        c_next = X[5:] + dt * cdot
        mk = model(t)
        sol = solve_ivp(lambda s, x: py_rhs(s, x, w, mk), (t, t + dt), X[:5], method=method,
                        rtol=rtol, atol=atol)
        X = np.r_[sol.y[:, -1], c_next]
    return T, XL


def convergence_study(params: Params, controller: str = "C1", scenario: str = "known", *,
                      substeps=(1, 2, 4, 8, 16), t_final: float = 0.3, **overrides) -> dict:
    """Error of the RK4 simulator against :func:`reference_run` as ``substeps`` grows.

    Returns ``{"substeps": [...], "max_abs_dF_e_N": [...], "max_abs_dx_m": [...],
    "observed_order": [...]}`` (order from successive halvings of the step, expected 4).
    """
    T, Xref = reference_run(params, controller, scenario, t_final=t_final, **overrides)
    K = np.where(T >= scenario_setup(params, scenario, **overrides)[0][idx("t_switch")],
                 *(scenario_setup(params, scenario, **overrides)[0][[idx("K_e_final"),
                                                                     idx("K_e")]]))
    B_e = scenario_setup(params, scenario, **overrides)[0][idx("B_e")]
    Fe_ref = K * Xref[:, 0] + B_e * Xref[:, 2]
    errs, dx = [], []
    for s in substeps:
        res = simulate(params, controller, scenario, t_final=t_final, substeps=int(s), **overrides)
        errs.append(float(np.max(np.abs(res.F_e - Fe_ref))))
        dx.append(float(np.max(np.abs(res.x[:, 1] - Xref[:, 1]))))
    order = [float(np.log2(errs[i] / errs[i + 1])) if errs[i + 1] > 0 else math.nan
             for i in range(len(errs) - 1)]
    return {"substeps": [int(s) for s in substeps], "max_abs_dF_e_N": errs,
            "max_abs_dx_cyl_m": dx, "observed_order": order}


# ----------------------------------------------------------------------------- scenarios


MODES = ("sampled", "continuous")


def _ranges(grid, ok):
    """Maximal intervals ``[lo, hi]`` of ``grid`` where ``ok`` holds (grid values)."""
    out, start = [], None
    for g, o in zip(grid, ok):
        if o and start is None:
            start = g
        if not o and start is not None:
            out.append([float(start), float(prev)])
            start = None
        prev = g
    if start is not None:
        out.append([float(start), float(grid[-1])])
    return out


def _fmt(v, unit=""):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{v:.3g}{(' ' + unit) if unit else ''}"


@dataclass(frozen=True)
class SimulationAnalysis:
    """All simulated scenarios (Figs. 4-10), the parameter sweeps and their ledger verdicts.

    Attributes
    ----------
    runs : dict
        ``(mode, scenario, controller) -> SimulationResult`` for ``mode`` in :data:`MODES`,
        ``scenario`` in ``rigid, adaptive, variable`` and ``C1``-``C4``, with the parameter file's
        D_p; modes ``"sampled-Dp_alt"`` and ``"continuous-Dp_alt"`` at the displacement
        ``D_p_alt`` where most PID runs work (from the D_p sweep).
    sweeps : dict
        JSON-ready parameter sweeps (``D_p`` for C2-C4, ``k2``, plant ``beta_e`` and ``dt`` for
        C1) with the stable ranges.
    sign_runs : dict
        Printed-sign (+1) and corrected-sign (-1) PID runs.
    """

    params: Params
    runs: dict
    sweeps: dict
    sign_runs: dict
    D_p_alt: float
    reference_traces: dict = field(default_factory=dict)

    def scenario_rows(self) -> list:
        """One JSON row per run.

        A failed run has ``null`` tracking metrics and estimates (the values up to the failure
        would read as good tracking), ``t_failed_s`` and ``message``; what was measured up to
        the failure is kept under ``partial_metrics_until_failure``.
        """
        rows = []
        partial_keys = ("rms_force_error_N", "max_force_error_N", "x_p_min_m", "x_p_max_m",
                        "max_abs_w_p_rad_s", "K_e_hat_final", "B_e_hat_final")
        for (mode, scen, ctrl), r in self.runs.items():
            m = r.metrics
            adaptive = scen in ("adaptive", "variable")
            ok = not r.failed
            row = {
                "name": scen, "mode": mode, "controller": ctrl,
                "D_p_m3_per_rad": r.options["P"]["D_p"],
                "rms_force_error_N": m["rms_force_error_N"] if ok else None,
                "max_force_error_N": m["max_force_error_N"] if ok else None,
                "steady_state_error_N": m["steady_state_error_N"] if ok else None,
                "settling_time_s": m["settling_time_s"] if ok else None,
                "x_p_min_m": m["x_p_min_m"], "x_p_max_m": m["x_p_max_m"],
                "max_abs_w_p_rad_s": m["max_abs_w_p_rad_s"],
                "K_e_hat_final": m["K_e_hat_final"] if (adaptive and ok) else None,
                "B_e_hat_final": m["B_e_hat_final"] if (adaptive and ok) else None,
                "failed": r.failed, "t_failed_s": None if ok else r.t_failed_s,
                "message": r.message,
            }
            if not ok:
                row["partial_metrics_until_failure"] = {k: m[k] for k in partial_keys}
            rows.append(row)
        return rows

    def summary(self) -> dict:
        """``{"scenarios": [...], "sweeps": {...}, "definitions": {...}}`` (JSON-ready; NaN -> None)."""
        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, (np.floating, np.integer)):
                return clean(v.item())
            return v
        return clean({
            "scenarios": self.scenario_rows(),
            "sweeps": self.sweeps,
            "D_p_alt_m3_per_rad": self.D_p_alt,
            "definitions": {
                "steady_state_error_N": "mean |E| = |F_r - F_s| over the last second of the run",
                "rms_force_error_N": "RMS of E over the samples of the whole run",
                "settling_time_s": "time after the end of the ramp (t_start + t_rise) from which "
                                   "|E| stays within 1 % of F_max; null if it never settles",
                "sampled": f"control law sampled every run.dt = {self.params.run.dt} s with a "
                           "zero-order hold, plant RK4 with run.substeps steps per period",
                "continuous": "control law evaluated at every RK4 stage",
                "failed": "the run hit an end-stop, went non-finite, diverged (|F_1| > F_div) "
                          "or its RK4 step is outside the stability region of the fastest plant "
                          "mode; its tracking metrics are then null",
                "t_failed_s": "time at which a failed run stopped (0 for an RK4-unstable step)",
                "partial_metrics_until_failure": "metrics of a failed run over the samples "
                                                 "before it stopped; not a tracking result",
            },
        })

    def checks(self) -> list:
        """Ledger verdicts computed from the metrics (section ``simulation``)."""
        from .simulate_checks import simulation_checks

        return simulation_checks(self)


def _sweep_status(params, controller, scenario, name, grid, **kw):
    b = simulate_batch(params, controller, scenario, values={name: grid}, **kw)
    ok = ((b.status == 0)
          & (b.metrics["mean_abs_E_last_s"] < WORKS_SS_FRACTION * params.reference.F_max))
    return {"grid": [float(g) for g in grid], "status": [int(s) for s in b.status],
            "steady_state_error_N": [float(v) for v in b.metrics["mean_abs_E_last_s"]],
            "ok": [bool(o) for o in ok], "ok_ranges": _ranges(grid, ok)}


def analyse(params: Params, *, t_final: float | None = None) -> SimulationAnalysis:
    """Run the paper's scenarios for C1-C4 (sampled and continuous) and the diagnostic sweeps.

    The sweeps answer why a run fails: the displacement ``D_p`` for the PID loops C2-C4 (their
    loop gain is proportional to ``D_p``), and ``k2``, the plant's ``beta_e`` and ``dt`` for the
    DRC C1 at the paper's gains.  A stable-range criterion is: the run completes and the mean
    ``|E|`` over the last second is below 5 % of ``F_max``.
    """
    runs = {}
    for mode in MODES:
        for scen in ("rigid", "adaptive", "variable"):
            for ctrl in CONTROLLERS:
                runs[(mode, scen, ctrl)] = simulate(params, ctrl, scen, on_failure="flag",
                                                    continuous=(mode == "continuous"),
                                                    t_final=t_final)
    sweeps = {}
    D_grid = np.logspace(-9, -4, 41)
    oks = []
    sses = []
    for ctrl in ("C2", "C3", "C4"):
        for scen in ("rigid", "adaptive"):
            sw = _sweep_status(params, ctrl, scen, "D_p", D_grid, t_final=t_final)
            sweeps[f"D_p/{ctrl}/{scen}"] = sw
            oks.append(sw["ok"])
            sses.append(np.where(sw["ok"], sw["steady_state_error_N"], np.inf))
    oks = np.array(oks)
    ok_all = oks.all(axis=0)
    # D_p_alt: where most PID runs work; ties -> smallest worst steady error among them
    n_ok = oks.sum(axis=0)
    worst = np.array([np.max(np.array(sses)[oks[:, j], j]) if n_ok[j] else np.inf
                      for j in range(len(D_grid))])
    cand = np.nonzero(n_ok == n_ok.max())[0]
    j_alt = int(cand[np.argmin(worst[cand])])
    D_alt = float(D_grid[j_alt])
    sweeps["D_p/all_pid"] = {"grid": [float(g) for g in D_grid], "ok": ok_all.tolist(),
                             "n_ok": n_ok.tolist(), "ok_ranges": _ranges(D_grid, ok_all),
                             "n_ok_at_alt": int(n_ok[j_alt])}
    for mode in MODES:
        for scen in ("rigid", "adaptive", "variable"):
            for ctrl in CONTROLLERS:
                runs[(f"{mode}-Dp_alt", scen, ctrl)] = simulate(
                    params, ctrl, scen, on_failure="flag", D_p=D_alt, t_final=t_final,
                    continuous=(mode == "continuous"))
    # grids relative to the parameter file's values (each includes the file's value, factor 1)
    k2_grid = params.drc.k2 * np.array([0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18,
                                        0.2, 0.3, 0.4, 0.6, 1.0])
    sweeps["k2/C1/rigid"] = _sweep_status(params, "C1", "rigid", "k2", k2_grid, t_final=t_final)
    bp_grid = params.controller.beta_e * np.logspace(-1.0, 0.75, 15)
    sweeps["beta_p/C1/rigid"] = _sweep_status(params, "C1", "rigid", "beta_p", bp_grid,
                                              t_final=t_final)
    dts = [float(f * params.run.dt) for f in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0)]
    dt_ok = []
    for dt in dts:
        sub = max(1, int(round(params.run.substeps * dt / params.run.dt)))
        r = simulate(params, "C1", "rigid", dt=dt, substeps=sub, on_failure="flag",
                     t_final=min(3.0, t_final or params.run.t_final))
        dt_ok.append(not r.failed and r.metrics["max_force_error_N"] < 0.05 * params.reference.F_max)
    sweeps["dt/C1/rigid"] = {"grid": dts, "ok": dt_ok, "ok_ranges": _ranges(dts, dt_ok)}
    # the same question answered by the linearised sampled-data loop (linearize)
    from .linearize import sampled_loop_eigenvalues

    K_r = params.environment.K_e_rigid
    F_lin = 0.5 * params.reference.F_max

    def _rho(p, **kw):
        ev = sampled_loop_eigenvalues(p, "C1", K_e=K_r, F_op=F_lin, **kw)
        dom = ev[int(np.argmax(np.abs(ev)))]
        return float(np.abs(dom)), [float(dom.real), float(dom.imag)]

    lin = {"k2": [], "beta_p": [], "dt": []}
    for k2 in k2_grid:
        lin["k2"].append(_rho(params.replace("drc", k2=float(k2)))[0])
    for bp in bp_grid:
        lin["beta_p"].append(_rho(params, beta_p=float(bp))[0])
    for dt in dts:
        lin["dt"].append(_rho(params, dt=float(dt))[0])
    rho0, dom0 = _rho(params)
    sweeps["linear_sampled/C1/rigid"] = {
        "spectral_radius": lin, "grids": {"k2": [float(g) for g in k2_grid],
                                          "beta_p": [float(g) for g in bp_grid], "dt": dts},
        "paper_gains_spectral_radius": rho0, "paper_gains_dominant_eigenvalue": dom0,
        "stable_ranges": {"k2": _ranges(k2_grid, np.array(lin["k2"]) < 1),
                          "beta_p": _ranges(bp_grid, np.array(lin["beta_p"]) < 1),
                          "dt": _ranges(dts, np.array(lin["dt"]) < 1)},
        "operating_point": {"F_op_N": F_lin, "K_e_N_per_m": K_r}}
    import control as ct

    from .linearize import full_order_loop

    L = full_order_loop(params, "C1", K_e=K_r, F_op=F_lin)
    gm, pm, _, w_pc, w_gc, _ = ct.stability_margins(ct.ss(L.loop_A, L.loop_B, L.loop_C,
                                                          L.loop_D))
    sweeps["linear_sampled/C1/rigid"].update(
        continuous_loop_crossover_rad_s=float(w_gc), continuous_loop_phase_margin_deg=float(pm),
        continuous_loop_gain_margin=float(gm), nyquist_rad_s=math.pi / params.run.dt)
    sign_runs = {}
    for sign in (1.0, -1.0):
        p2 = params.replace("pid_position", sign=sign)
        sign_runs[("C4", sign)] = simulate(p2, "C4", "known", on_failure="flag", t_final=t_final)
        p3 = params.replace("pid_force", sign=sign)
        sign_runs[("C3", sign)] = simulate(p3, "C3", "known", on_failure="flag",
                                           t_final=t_final,
                                           D_p=D_alt)
    from .reference import force_reference

    t_ref = np.linspace(0.0, t_final or params.run.t_final, 2001)
    ref = {"t": t_ref, "F_r": force_reference(t_ref, params.reference, order=3)}
    return SimulationAnalysis(params=params, runs=runs, sweeps=sweeps, sign_runs=sign_runs,
                              D_p_alt=D_alt, reference_traces=ref)
