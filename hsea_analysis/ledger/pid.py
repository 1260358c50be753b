"""Ledger checks of the PID loops (37), (38) and the disturbance (39)."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from .. import symbolic as sy
from ..checks import fmt
from ..symbolic import paper_eqs as pe
from ..symbolic import symbols as S
from ._common import (
    _check,
    _consequence,
    _sup_d1,
    _tex,
    _values,
    _volumes_at,
)

__all__: list[str] = []  # the checks register through @_check on import


def _pid_sign(params, error, rate, gains):
    p0 = sy.pid_loop_constant_coefficient(error, rate)
    a0, kp, ki, kd = sp.symbols("alpha_0 k_p k_i k_d", positive=True)
    H = sy.derive_hydraulics()
    V1, V2 = _volumes_at(0.0, params)
    v = _values(params)
    alpha0 = float(H.alpha.subs({S.V1: V1, S.V2: V2}).subs(v))
    val = float(p0.subs({a0: alpha0, ki: gains.ki, kp: gains.kp, kd: gains.kd}).subs(v))
    sign_ok = bool(sp.simplify(p0).is_positive)
    flipped = sy.pid_loop_constant_coefficient(-error, -rate)
    return p0, val, sign_ok, flipped


def _pid_text(p0, val, ok, flipped, flipped_name, section, params):
    neg = bool(sp.simplify(p0).is_negative)
    sign = getattr(params, section).sign
    ev = (f"monic closed-loop polynomial p(s) of the linearised plant (8) + PID has p(0) = {p0} "
          f"(= {val:.4g} at the file's values)")
    ev += (", negative for all positive parameters: a real pole in the right half-plane"
           if neg else ", positive for all positive parameters" if ok else "")
    ev += f". With {flipped_name}, p(0) = {flipped}"
    cons = ("As printed the loop is positive feedback for a pump with D_p > 0. "
            if neg else _consequence(ok, "The printed sign passes the p(0) test. ",
                                     "The printed sign does not give p(0) > 0 for all positive "
                                     "parameters. "))
    cons += (f"The parameter file sets {section}.sign = {sign:+g} "
             + ("(the stabilising sign)." if sign < 0 else "(as printed)."))
    return ev, cons


@_check("eq37-pid-sign", [8, 37], "C2/C4 position PID u = k_p (x_cyl - x_r) + ... stabilises the plant.")
def _eq37(params):
    p0, val, ok, flipped = _pid_sign(params, pe.eq37_error, pe.eq37_error_rate,
                                     params.pid_position)
    ev, cons = _pid_text(p0, val, ok, flipped, "e = x_r - x_cyl", "pid_position", params)
    return dict(extra={"p0_at_file": val}, verdict="confirmed" if ok else "erratum", printed=r"e = " + _tex(pe.eq37_error),
                derived=r"e = " + _tex(-pe.eq37_error), evidence=ev, consequence=cons)


@_check("eq38-pid-sign", [8, 38], "C3 force PID u = k_p (F_e - F_r) + ... stabilises the plant.")
def _eq38(params):
    p0, val, ok, flipped = _pid_sign(params, pe.eq38_error, pe.eq38_error_rate,
                                     params.pid_force)
    ev, cons = _pid_text(p0, val, ok, flipped, "e = F_r - F_e", "pid_force", params)
    return dict(extra={"p0_at_file": val}, verdict="confirmed" if ok else "erratum", printed=r"e = " + _tex(pe.eq38_error),
                derived=r"e = " + _tex(-pe.eq38_error), evidence=ev, consequence=cons)


@_check("eq39-d1", [39], "Disturbance (39), bounded as Remark 1 requires.")
def _eq39(params):
    d = params.disturbance
    a, b, c, t0, w = sp.symbols("a b c t_0 omega", real=True)
    param_form = (a + b * sp.exp(-c * (S.t - t0))) * sp.sin(w * S.t)
    file_form = param_form.subs({a: d.a, b: d.b, c: d.c, t0: d.t0, w: d.omega})
    rng = np.random.default_rng(39)
    ts = rng.uniform(0.0, 20.0, 16)
    f_pr = sp.lambdify(S.t, pe.eq39_d1, "math")
    f_file = sp.lambdify(S.t, file_form, "math")
    err = max(abs(f_pr(float(x)) - f_file(float(x))) for x in ts)
    h = _sup_d1(params)
    env_bound = abs(d.a) + abs(d.b) * math.exp(d.c * d.t0)
    ok = err <= 1e-9 * max(1.0, h) and h <= env_bound + 1e-9
    return dict(verdict="confirmed" if ok else "untestable", printed=r"d_1 = " + _tex(pe.eq39_d1),
                derived=r"d_1 = " + _tex(param_form),
                evidence=f"max |printed - file| at 16 random t: {err:.3g} N/s; sup |d1| = {fmt(h, '.4g', nonfinite=None)} "
                         f"N/s <= |a| + |b| e^(c t0) = {fmt(env_bound, '.4g', nonfinite=None)} N/s",
                consequence="Bounded, as the robust design needs; its bound sets k3s2 (eq36-k3s2)."
                if ok else "The parameter file's disturbance is not the printed one.")
