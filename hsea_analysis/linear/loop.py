"""Linearisation of the continuous closed loops plant + C1 (DRC) and plant + C2 (PID) with the impedance model.

The Jacobians are analytic (sympy-generated: :mod:`hsea_analysis._linearize_codegen` writes
:mod:`hsea_analysis.linear._generated`).  The loop is linearised about the equilibrium with a
constant force ``F_op`` against a known environment ``(K_e, B_e, x_e)``, no disturbance.

Stable API (consumed by the frequency analysis)::

    loop = full_order_loop(params, controller="C1" | "C2", F_op=..., K_e=..., B_e=...)
    loop.A, loop.B, loop.C, loop.D              # closed loop F_r -> (F_s, E)
    loop.loop_A, loop.loop_B, loop.loop_C, loop.loop_D   # L(s) broken at the pump input w_p
"""

from __future__ import annotations

import dataclasses
from contextlib import nullcontext
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..model.equilibrium import pump_speed, rest_positions, x_e_for
from ..model.layout import P_NAMES, idx, pack
from ..params import Params
from . import _generated as _g
from .sampled import sample_loop, sample_with_reference
from .systems import StateSpaceBatch

__all__ = ["LinearLoop", "LoopBatch", "full_order_loop", "loop_batch", "operating_point",
           "pid_gains", "pid_integral_state", "sampled_loop_eigenvalues"]

OUTPUT_NAMES = ("F_s", "E")


@dataclass(frozen=True)
class LinearLoop:
    """Linear model of one closed loop about an operating point.

    Attributes
    ----------
    controller : str
        ``"C1"`` or ``"C2"``; ``variant`` is the DRC variant (``consistent``/``backstepping``).
    state_names : tuple of str
        ``x_load, x_cyl, xdot_load, xdot_cyl, F_1, x_p, v_p`` (+ ``integral`` for C2).
    x_op : ndarray
        Equilibrium state; ``w_op`` the pump speed there [rad/s] (it balances the leakage).
    A, B, C, D : ndarray
        Closed loop from ``F_r`` [N] to ``(F_s, E)`` [N], proper: the feed-forward of
        ``F_r', F_r'', F_r'''`` is absorbed by a change of state (``x = xi + G1 F_r + G2 F_r' +
        B3 F_r''``), so the state of this realisation is ``xi``, not ``x``.
    B_derivs : ndarray, shape (n, 4)
        Input matrices of ``x' = A x + sum_k B_derivs[:, k] F_r^(k)`` in the original state.
    loop_A, loop_B, loop_C, loop_D : ndarray
        ``L(s)`` with the loop broken at the pump input, negative-feedback convention: the plant
        is driven by ``w_in``, the output is ``-w_c`` (the controller's command), and closing
        ``w_in = -y`` gives back the closed loop.  ``control.margin(ss(loop_A, ...))`` gives
        gain and phase margins directly.
    J_X, J_w, J_r : ndarray, shapes (n, n), (n,), (n, 4)
        Raw Jacobians of the closed-loop rate with respect to the state (``w_p`` held), the pump
        speed ``w_p`` and ``r = (F_r, F_r', F_r'', F_r''')``.
    L_X, L_r : ndarray, shapes (n,), (4,)
        Gradient of the command ``w_c`` of the law with respect to the state and ``r``.
    K_s, M_t, m_load : float
        Spring stiffness [N/m], impedance mass [kg] and load mass [kg] used by the cuts.
    """

    controller: str
    variant: str
    state_names: tuple
    x_op: np.ndarray
    w_op: float
    F_op: float
    K_e: float
    B_e: float
    x_e: float
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    B_derivs: np.ndarray
    loop_A: np.ndarray
    loop_B: np.ndarray
    loop_C: np.ndarray
    loop_D: np.ndarray
    J_X: np.ndarray
    J_w: np.ndarray
    J_r: np.ndarray
    L_X: np.ndarray
    L_r: np.ndarray
    K_s: float
    M_t: float
    m_load: float
    output_names: tuple = OUTPUT_NAMES

    def eigenvalues(self) -> np.ndarray:
        """Closed-loop poles [1/s]."""
        return np.linalg.eigvals(self.A)

    def is_stable(self) -> bool:
        return bool(np.max(self.eigenvalues().real) < 0)

    def frequency_response(self, omega) -> np.ndarray:
        """Closed-loop ``(F_s/F_r, E/F_r)`` at ``omega`` [rad/s], shape ``(len(omega), 2)``."""
        return _fr(self.A, self.B, self.C, self.D, omega)

    def loop_frequency_response(self, omega) -> np.ndarray:
        """``L(j omega)`` at the pump input, shape ``(len(omega),)``."""
        return _fr(self.loop_A, self.loop_B, self.loop_C, self.loop_D, omega)[:, 0]

    def loop_wp(self, dt: float | None = None) -> StateSpaceBatch:
        """``L`` broken at the pump speed ``w_p`` (one row), continuous or sampled at ``dt`` [s].

        The plant is driven by ``w_in``, the loop returns ``w_out = L_X X``; ``L = -w_out/w_in``.
        Sampled: ZOH plant, forward-Euler controller states (:func:`.sampled.sample_loop`).
        """
        A, B = self.J_X[None], self.J_w[None, :, None]
        C, D = -self.L_X[None, None, :], np.zeros((1, 1, 1))
        if dt is None:
            return StateSpaceBatch(A, B, C, D)
        Ad, Bd = sample_loop(A, B, dt)
        return StateSpaceBatch(Ad, Bd, C, D, float(dt))

    def loop_E(self) -> StateSpaceBatch:
        """``F_s/E_in`` with the impedance loop cut at the force error ``E`` (C2 only).

        The inner loop is closed; the spring force is removed from the filter input and
        ``E_in`` injected there instead: the full-order counterpart of the ideal ``G/Z_t``.
        C1's law also uses ``E'``, so that cut is not a proper loop gain for it.
        """
        if self.controller != "C2":
            raise ValueError(f"loop_E is defined for C2 only; got {self.controller!r}")
        k = self.A.shape[0]
        A_E = self.A.copy()
        A_E[6, 0] = 0.0
        A_E[6, 1] = 0.0
        BE = np.zeros((k, 1))
        BE[6, 0] = 1.0 / self.M_t
        CF = np.zeros((1, k))
        CF[0, 0], CF[0, 1] = -self.K_s, self.K_s
        return StateSpaceBatch(A_E[None], BE[None], CF[None], np.zeros((1, 1, 1)))

    def port_admittance(self) -> StateSpaceBatch:
        """Driving-point admittance ``V_load/F_env`` with the environment removed (one row)."""
        k = self.A.shape[0]
        A0 = self.A.copy()
        A0[2, 0] += self.K_e / self.m_load
        A0[2, 2] += self.B_e / self.m_load
        Bf = np.zeros((k, 1))
        Bf[2, 0] = 1.0 / self.m_load
        Cv = np.zeros((1, k))
        Cv[0, 2] = 1.0
        return StateSpaceBatch(A0[None], Bf[None], Cv[None], np.zeros((1, 1, 1)))

    def sampled(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """``(M, N)`` of ``X_{k+1} = M X_k + N r_k`` with the law sampled at ``dt`` [s].

        ZOH on ``w_p``, forward-Euler controller states (:func:`.sampled.sample_with_reference`);
        states as :attr:`state_names` (deviations from :attr:`x_op`), ``r`` as :attr:`J_r`.
        """
        return sample_with_reference(self.J_X, self.J_w, self.J_r, self.L_X, self.L_r, dt)


def _fr(A, B, C, D, omega):
    omega = np.atleast_1d(np.asarray(omega, float))
    n = A.shape[0]
    out = np.empty((len(omega), C.shape[0]), complex)
    for i, w in enumerate(omega):
        out[i] = (C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D)[:, 0]
    return out


#: ``(name, slot)`` of every parameter argument of the generated functions; ``slot`` is None
#: for the arguments taken from elsewhere (``ks2``, the PID gains)
_PARAM_SLOTS = tuple((n, idx(n) if n in P_NAMES else None) for n in _g.PARAM_ARGS)
_STATES = ("x_load", "x_cyl", "xdot_load", "xdot_cyl", "F_1", "x_p", "v_p")


@lru_cache(maxsize=None)
def _field_names(cls) -> tuple:
    return tuple(f.name for f in dataclasses.fields(cls))


def _args(P, ks2, pid):
    """Parameter arguments of the generated functions (``_generated.PARAM_ARGS``), in order.

    Packed slots by name (the columns of a ``(b, NP)`` ``P``: the arguments of ``b`` points);
    the robust gain ``ks2`` [1/s] and the position PID's gains ``pid`` (a dict by field name,
    or ``params.pid_position``) are not slots of these names.
    """
    if not isinstance(pid, dict):
        pid = {n: getattr(pid, n) for n in _field_names(type(pid))}
    return [ks2 if n == "ks2" else pid[n] if i is None else P.T[i] for n, i in _PARAM_SLOTS]


def pid_gains(params: Params) -> dict:
    """The position PID's gains ``params.pid_position`` by field name (generated arguments)."""
    pid = params.pid_position
    return {n: getattr(pid, n) for n in _field_names(type(pid))}


def _pack_loop(params, controller, variant, robust, K_e, B_e, overrides):
    """The packed ``P`` of the loop (before its ``x_e`` is placed)."""
    if controller not in ("C1", "C2"):
        raise ValueError(f"controller must be 'C1' or 'C2'; got {controller!r}")
    if controller == "C1" and variant not in ("consistent", "backstepping"):
        raise ValueError(f"variant must be 'consistent' or 'backstepping'; got {variant!r}")
    return pack(params, K_e=K_e, B_e=B_e,
                drc_variant=variant if controller == "C1" else "consistent", drc_robust=robust,
                **overrides)


def operating_point(params: Params, controller: str = "C1", *, F_op: float | None = None,
                    K_e: float | None = None, B_e: float | None = None, x_e: float | None = None,
                    x_cyl: float | None = None, **overrides):
    """Equilibrium ``(X_op, w_op, x_e)`` holding the force ``F_op`` [N] against ``K_e``.

    ``x_cyl`` [m], if given, places the environment so that the piston sits there:
    ``x_e = x_cyl - F_op / K_es``.  At rest ``F_1 = F_s = F_e = F_op``; the pump turns at
    ``w_op = -phi_p F_op / alpha_p`` to make up the leakage; for C2 the integrator holds
    ``I = w_op / (sign k_i)``.
    """
    P = pack(params, K_e=K_e, B_e=B_e, **{k: v for k, v in overrides.items()
                                          if k in ("beta_p", "beta_c", "D_p")})
    F, x_e = _place(params, P, F_op, x_e, x_cyl)
    X, w_op, faults = _equilibria(P, controller, pid_gains(params), F, x_e)
    if faults:
        raise faults[0]
    return X[0], float(w_op[0]), x_e


def _place(params, P, F_op, x_e, x_cyl):
    """``(F_op, x_e)`` of one loop: the defaults, ``x_cyl`` placing the environment."""
    F = params.reference.F_max if F_op is None else float(F_op)
    if x_cyl is not None:
        x_e = x_e_for(x_cyl, F, P[idx("K_e")], P[idx("K_s")])
    return F, (P[idx("x_e")] if x_e is None else float(x_e))


def _equilibria(P, controller, pid, F, x_e):
    """``(X, w_op, faults)`` of the loops of packed ``P`` (shape (NP,), or (b, NP) for ``b``
    loops with ``pid``, ``F``, ``x_e`` of shape (b,)): ``X`` (b, n), ``w_op`` (b,), ``faults``
    ``{loop: ValueError}`` for the loops without an equilibrium."""
    Ke, Ks, xl = P.T[idx("K_e")], P.T[idx("K_s")], P.T[idx("x_lim1")]
    x1, x2 = rest_positions(x_e, F, Ke, Ks)
    w_op = np.atleast_1d(pump_speed(x2, F, P))
    b = w_op.size
    n = 8 if controller == "C2" else 7
    X = np.zeros((b, n))
    X[:, 0], X[:, 1], X[:, 4] = x1, x2, F
    faults = {}
    for i in np.flatnonzero(~(np.abs(x2) < xl)):
        x2i, xli = np.atleast_1d(x2)[i], np.atleast_1d(xl)[i]
        faults[int(i)] = ValueError(
            f"operating point x_cyl = {x2i:.4g} m is outside the stroke |x_cyl| < x_lim1 = "
            f"{xli:.4g} m; lower F_op or move x_e")
    if controller == "C2":
        gains = np.broadcast_arrays(w_op, pid["ki"], pid["sign"])
        for i, (w, ki, sg) in enumerate(zip(*(g.tolist() for g in gains))):
            try:
                X[i, 7] = pid_integral_state(w, ki, sg)
            except ValueError as exc:
                faults.setdefault(i, exc)
    return X, w_op, faults


def pid_integral_state(w_op: float, ki: float, sign: float) -> float:
    """Integral state of the position PID (37) that holds the pump speed ``w_op`` [rad/s].

    At an equilibrium the position error is zero, so the integral term alone supplies
    ``w_op``: ``sign ki integ = w_op`` (``ki``, ``sign``: ``pid_position.ki``, ``.sign``).

    Raises
    ------
    ValueError
        When ``pid_position.ki = 0`` and ``w_op != 0`` (leakage ``L_p > 0``): without integral
        action no equilibrium exists at this force (the PID needs a position error to supply
        ``w_op``, and that error makes the integral state ramp).
    """
    if ki == 0.0:
        if w_op == 0.0:
            return 0.0
        raise ValueError(f"pid_position.ki = 0: no equilibrium of C2 at this force, the integral "
                         f"term cannot supply the leakage pump speed w_op = {w_op:.4g} rad/s "
                         f"(the position error that would supply it makes the integral state "
                         f"ramp)")
    return w_op / (sign * ki)


def _stacked(v, b):
    """(b, ...) array of a generated list (nested once or not) whose entries are constants or
    arrays of shape (b,); ``b = None``: one loop of floats."""
    if b is None:
        return np.array(v, float)[None]
    rows = v if isinstance(v[0], list) else [v]
    out = np.empty((len(rows), len(rows[0]), b))
    for i, row in enumerate(rows):
        for j, e in enumerate(row):
            out[i, j] = e
    out = np.ascontiguousarray(np.moveaxis(out, -1, 0))
    return out if isinstance(v[0], list) else out[:, 0]


@dataclass(frozen=True)
class LoopBatch:
    """``b`` linearised closed loops of one controller law, stacked (leading axis ``b``).

    Built by :func:`loop_batch`; the arrays are those of :class:`LinearLoop` (``B`` is
    ``G0``), one row per loop.  ``faults[i]`` is the exception of a loop without an
    equilibrium (its row holds no meaningful numbers); :meth:`loop` gives one loop.
    """

    controller: str
    variant: str
    X: np.ndarray
    w_op: np.ndarray
    F_op: np.ndarray
    x_e: np.ndarray
    P: np.ndarray
    J_X: np.ndarray
    J_w: np.ndarray
    J_r: np.ndarray
    L_X: np.ndarray
    L_r: np.ndarray
    A: np.ndarray
    B_derivs: np.ndarray
    G0: np.ndarray
    C: np.ndarray
    D: np.ndarray
    faults: dict

    @property
    def ok(self) -> np.ndarray:
        """Bool (b,): the loops that have an equilibrium."""
        ok = np.ones(len(self.w_op), dtype=bool)
        ok[list(self.faults)] = False
        return ok

    def loop(self, i: int) -> LinearLoop:
        """Loop ``i`` as a :class:`LinearLoop` (raises its fault, if it has one)."""
        if i in self.faults:
            raise self.faults[i]
        P = self.P[i] if self.P.ndim == 2 else self.P
        n = self.A.shape[1]
        K_s = P[idx("K_s")]
        return LinearLoop(
            controller=self.controller, variant=self.variant,
            state_names=_STATES + (("integral",) if n == 8 else ()), x_op=self.X[i],
            w_op=float(self.w_op[i]), F_op=float(self.X[i, 4]), K_e=float(P[idx("K_e")]),
            B_e=float(P[idx("B_e")]), x_e=float(np.atleast_1d(self.x_e)[i]),
            A=self.A[i], B=self.G0[i], C=self.C[i], D=self.D[i], B_derivs=self.B_derivs[i],
            loop_A=self.J_X[i], loop_B=self.J_w[i][:, None], loop_C=-self.L_X[i][None, :],
            loop_D=np.zeros((1, 1)), J_X=self.J_X[i], J_w=self.J_w[i], J_r=self.J_r[i],
            L_X=self.L_X[i], L_r=self.L_r[i], K_s=float(K_s), M_t=float(P[idx("M_t")]),
            m_load=float(P[idx("m_load")]))


def loop_batch(P: np.ndarray, pid: dict, controller: str = "C1", *, F_op, x_e,
               variant: str = "consistent", robust="corrected") -> LoopBatch:
    """Linearise ``b`` loops of plant + ``controller`` at once (the one implementation).

    Parameters
    ----------
    P : ndarray, shape (b, NP), or (NP,) for one loop
        Packed vectors of the loops (:func:`~hsea_analysis.model.layout.pack`, with the
        loop's ``K_e``, ``B_e``); their ``x_e`` slot is set to ``x_e``.
    pid : dict
        Position PID gains by field name (:func:`pid_gains`), floats or arrays of shape (b,).
    controller, variant : str
        As :func:`full_order_loop`.
    F_op, x_e : float or ndarray, shape (b,)
        Force level [N] and environment position [m] of each loop.
    robust : str or ndarray of str, shape (b,)
        Reading of ``k3s2`` of each loop (``"corrected"`` or ``"printed"``).

    Returns
    -------
    LoopBatch
        The numbers of each loop are those of the loop alone: the generated functions are
        evaluated elementwise (numpy's ``+ - * /`` round as on floats, powers go through
        Python's float power) and the products are per-loop matrix products.
    """
    one = P.ndim == 1
    b = None if one else P.shape[0]
    P = P.copy()
    P.T[idx("x_e")] = x_e
    X, w_op, faults = _equilibria(P, controller, pid, F_op, x_e)
    k3s2 = P.T[idx("k3s2")]
    if isinstance(robust, str):
        ks2 = abs(k3s2) if robust == "corrected" else k3s2
    else:
        ks2 = np.where(np.asarray(robust) == "corrected", np.abs(k3s2), k3s2)
    par = _args(P, ks2, pid)
    fn = getattr(_g, f"jacobians_{controller}_{variant}" if controller == "C1" else "jacobians_C2")
    Xs = [X[0, k] if one else X[:, k] for k in range(X.shape[1])]
    F = Xs[4]
    # a batch also evaluates the loops that have no equilibrium (their rows are not used)
    with np.errstate(all="ignore") if b else nullcontext():
        out = fn(*Xs, w_op[0] if one else w_op, F, 0.0, 0.0, 0.0, *par)
    JX, Jw, Jr, LX, Lr = (_stacked(v, b) for v in out[:5])
    w_c = np.array([float(out[5])]) if one else np.broadcast_to(np.asarray(out[5], float), (b,))
    diff = np.abs(w_c - w_op)
    # math.isclose(w_c, w_op, rel_tol=1e-6, abs_tol=1e-9 * max(1, |w_op|)), elementwise
    close = (w_c == w_op) | (np.isfinite(w_c) & np.isfinite(w_op) & (
        (diff <= np.abs(1e-6 * w_op)) | (diff <= np.abs(1e-6 * w_c))
        | (diff <= 1e-9 * np.maximum(1.0, np.abs(w_op)))))
    for i in np.flatnonzero(~close):
        faults.setdefault(int(i), RuntimeError(
            f"operating point is not an equilibrium of the {controller} law: "
            f"w_c = {float(w_c[i])!r} rad/s, w_op = {float(w_op[i])!r} rad/s"))
    A = JX + Jw[:, :, None] * LX[:, None, :]
    Bd = Jr + Jw[:, :, None] * Lr[:, None, :]
    m, n = A.shape[:2]
    K_s = np.atleast_1d(P.T[idx("K_s")])
    C = np.zeros((m, 2, n))
    C[:, 0, 0], C[:, 0, 1] = -K_s, K_s
    C[:, 1] = -C[:, 0]
    D0 = np.array([[0.0], [1.0]])
    B0, B1, B2, B3 = (Bd[:, :, k:k + 1].copy() for k in range(4))
    G2 = B2 + A @ B3
    G1 = B1 + A @ G2
    G0 = B0 + A @ G1
    scale = np.abs(C).max(axis=(1, 2)) * np.maximum(np.abs(G1).max(axis=(1, 2)), 1e-300)
    for name, M in (("C B3", C @ B3), ("C G2", C @ G2)):
        for i in np.flatnonzero(np.abs(M).max(axis=(1, 2)) > 1e-9 * np.maximum(scale, 1.0)):
            faults.setdefault(int(i), RuntimeError(
                f"closed loop from F_r is improper ({name} = {M[i].ravel()}); "
                "the F_r derivatives reach the outputs directly"))
    return LoopBatch(controller, variant if controller == "C1" else "pid", X, w_op,
                     np.atleast_1d(F), x_e, P, JX, Jw, Jr, LX, Lr, A, Bd, G0, C, C @ G1 + D0,
                     dict(sorted(faults.items())))


def full_order_loop(params: Params, controller: str = "C1", *, F_op: float | None = None,
                    K_e: float | None = None, B_e: float | None = None, x_e: float | None = None,
                    x_cyl: float | None = None, variant: str = "consistent",
                    robust: str = "corrected", **overrides) -> LinearLoop:
    """Linearise plant + ``controller`` (+ impedance model) about a force level.

    Parameters
    ----------
    params : Params
        Parameter set.
    controller : {"C1", "C2"}
        DRC (9)-(13) or position PID (37) on ``x_c = x_r + x_p`` (27).
    F_op : float, optional
        Force level [N]; default ``reference.F_max``.
    K_e, B_e : float, optional
        Environment [N/m, N s/m], known to the controller; default ``environment.K_e, B_e``.
    x_e, x_cyl : float, optional
        Environment location, or the piston position at the operating point [m].
    variant : {"consistent", "backstepping"}
        DRC step-2 law (see :mod:`hsea_analysis.controllers._codegen`).
    robust : {"corrected", "printed"}
        Sign convention of ``k3s2`` (see :func:`hsea_analysis.model.layout.pack`).
    **overrides
        ``beta_p``, ``beta_c``, ``D_p`` (as in :func:`~hsea_analysis.model.layout.pack`).

    Returns
    -------
    LinearLoop
        :func:`loop_batch` of this one loop.
    """
    P = _pack_loop(params, controller, variant, robust, K_e, B_e, overrides)
    F, x_e = _place(params, P, F_op, x_e, x_cyl)
    return loop_batch(P, pid_gains(params), controller, F_op=F, x_e=x_e, variant=variant,
                      robust=robust).loop(0)


def sampled_loop_eigenvalues(params: Params, controller: str = "C1", *, dt: float | None = None,
                             **kw) -> np.ndarray:
    """Eigenvalues of the linearised sampled-data loop (1 kHz ZOH of the simulator).

    The simulator holds ``w_p`` over each period and advances the controller states by forward
    Euler; linearised, one period maps ``(x_k, c_k)`` to
    ``x_{k+1} = Phi x_k + Gam w_k``, ``c_{k+1} = c_k + dt (A_cx x_k + A_cc c_k)`` with
    ``w_k = L_x x_k + L_c c_k`` and ``(Phi, Gam)`` the exact ZOH discretisation of the plant.
    The loop is stable iff all moduli are < 1.  Keyword arguments as :func:`full_order_loop`.
    """
    dt = params.run.dt if dt is None else float(dt)
    M, _ = full_order_loop(params, controller, **kw).sampled(dt)
    return np.linalg.eigvals(M)
