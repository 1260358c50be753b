"""Ledger checks of units: every printed relation, term by term, with the parameter model's units."""

from __future__ import annotations

import sympy as sp

from .. import symbolic as sy
from ..checks import Check
from ..params import Params
from ..symbolic import paper_eqs as pe
from ..symbolic import symbols as S
from ..symbolic import units as U
from ._common import (
    _tex,
)
from .impedance import _printed_laplace

__all__ = ["_unit_checks", "_units_table"]


def _laplace_units():
    um = dict(U.unit_map())
    for name in ("F_r", "F_s", "E"):
        um[sp.Symbol(name, real=True)] = "N*s"
    return um


def _pid_units(gains_section: str, params: Params):
    import dataclasses as dc
    um = dict(U.unit_map(params))
    sec = getattr(params, gains_section)
    syms = {}
    for f in dc.fields(sec):
        if f.name in ("kp", "ki", "kd"):
            sym = sp.Symbol(f"{f.name}_{gains_section}", positive=True)
            um[sym] = f.metadata["unit"]
            syms[f.name] = sym
    tau = sp.Symbol("tau_int", positive=True)  # the missing dt of the printed integral
    um[tau] = "s"
    return um, syms, tau


def _units_table(params: Params):
    """(id, equations, claim, lhs, rhs, corrected (lhs, rhs) or None, units) of every unit check."""
    um = U.unit_map(params)
    lap = _laplace_units()
    H = sy.derive_hydraulics()
    V3 = pe.V3
    rows = [
        ("units-eq1-cyl", [1], "piston balance (1)", pe.eq1_cyl.lhs, pe.eq1_cyl.rhs, None, um),
        ("units-eq1-load", [1], "load balance (1)", pe.eq1_load.lhs, pe.eq1_load.rhs, None, um),
        ("units-eq2-force", [2], "F_1 = P1 A1 - P2 A2", pe.eq2_force.lhs, pe.eq2_force.rhs, None, um),
        ("units-eq2-rate", [2], "force rate (2)", pe.eq2_rate.lhs, pe.eq2_rate.rhs, None, um),
        ("units-eq3", [3], "alpha (3) has the unit that (2) needs (N/rad)", S.alpha, pe.eq3_alpha,
         (S.alpha, H.alpha), um),
        ("units-eq4", [4], "beta (4) in N/m", S.beta, pe.eq4_beta, (S.beta, H.beta), um),
        ("units-eq5", [5], "varphi (5) in 1/s", S.varphi, pe.eq5_varphi, None, um),
        ("units-eq5-volumes", [5], "V1 = V_A0 + A1 x_cyl, V2 = V_B0 - A2 x_cyl", S.V1 + S.V2,
         pe.eq5_V1 + pe.eq5_V2, None, um),
        ("units-eq7", [7], "volume bounds (7)", S.V1 * 4, pe.eq7_V_Amin + pe.eq7_V_Amax
         + pe.eq7_V_Bmin + pe.eq7_V_Bmax, None, um),
        ("units-eq8-load", [8], "x3' row of (8)", S.xddot_load, pe.eq8_rhs[2], None, um),
        ("units-eq8-cyl", [8], "x4' row of (8)", S.xddot_cyl, pe.eq8_rhs[3], None, um),
        ("units-eq8-force", [8], "x5' row of (8)", S.Fdot_1, pe.eq8_rhs[4], None, um),
        ("units-eq9", [9], "x4eq = xdot_c - k1 z1", pe.x_4eq, pe.eq9_x4eq, None, um),
        ("units-eq10", [10], "z2' (10)", pe.xdot_4eq, pe.eq10_z2dot, None, um),
        ("units-eq11", [11], "x5eq (11) is a force", pe.x_5eq, pe.eq11_x5eqa + pe.eq11_x5eqs1,
         (pe.x_5eq, sy.minimal_laws()[1]), um),
        ("units-eq12", [12], "z3' (12)", pe.xdot_5eq, pe.eq12_z3dot, None, um),
        ("units-eq13", [13], "w_p (13) is a pump speed", S.w_p,
         (pe.eq13_w_a + pe.eq13_w_s1 + pe.eq13_w_s2) / pe.eq13_w_p_denominator, None, um),
        ("units-eq14", [14], "condition (14)(i)", pe.eq14_i.lhs, pe.eq14_i.rhs,
         (S.z3 * (S.w_s2 + S.d1), S.eps3), um),
        ("units-eq14-ii", [14], "condition (14)(ii)", pe.eq14_ii.lhs, pe.eq14_ii.rhs,
         (S.z3 * S.w_s2, sp.Integer(0)), um),
        ("units-eq15", [15], "V3 (15) adds commensurable terms", V3, pe.eq15_V3,
         (V3, (sp.Symbol("K_1", positive=True) * S.z1**2 + S.m_cyl * S.z2**2) / 2
          + S.z3**2 / (2 * sp.Symbol("K_3", positive=True))),
         {**um, sp.Symbol("K_1", positive=True): "N/m", sp.Symbol("K_3", positive=True): "N/m",
          V3: "J"}),
        ("units-eq16", [16], "V3' (16)", sp.Symbol("Vdot_3"), pe.eq16_line1, None,
         {**um, sp.Symbol("Vdot_3"): "N^2/s"}),
        ("units-eq17-lambda", [16, 17], "lambda = min{k1, k2, k3}", S.lam, pe.eq17_lambda,
         (S.lam, sp.Min(S.k1, S.k2 / S.m_cyl, S.k3)), um),
        ("units-eq17", [17], "bound (17)", V3, pe.eq17_bound, None, um),
        ("units-eq18", [18], "x_r (18)", S.x_r, pe.eq18_x_r, None, um),
        ("units-eq19", [19], "F_e_hat (19)", S.F_e_hat, pe.eq19_F_e_hat, None, um),
        ("units-eq20", [20], "estimation error (20)", pe.eq20_lhs, pe.eq20_rhs, None, um),
        ("units-eq21", [21], "F_e_tilde = phi^T theta_tilde", pe.eq20_lhs, pe.eq21_F_e_tilde, None, um),
        ("units-eq22-K", [22], "K_e_hat' row of (22)", S.K_e / S.t, pe.eq22_theta_tilde_dot[0],
         None, um),
        ("units-eq22-B", [22], "B_e_hat' row of (22)", S.B_e / S.t, pe.eq22_theta_tilde_dot[1],
         None, um),
        ("units-eq23", [23], "V (23) adds commensurable terms", sp.Symbol("V_a"), pe.eq23_V, None,
         {**um, sp.Symbol("V_a"): "N^2*s"}),
        ("units-eq24", [24], "V' (24)", sp.Symbol("V_a") / S.t, pe.eq24_middle, None,
         {**um, sp.Symbol("V_a"): "N^2*s"}),
        ("units-eq25", [25], "E = F_r - F_s", S.E, pe.eq25_E, None, um),
        ("units-eq26", [26], "x_p = E/Z_t", S.x_p, pe.eq26_x_p, None, um),
        ("units-eq27", [27], "x_c = x_r + x_p", S.x_c, pe.eq27_x_c, None, um),
        ("units-eq28", [28], "x_r (28)", S.x_r, pe.eq28_x_r, None, um),
        ("units-eq29", [29], "K_es (29)", S.K_es, pe.eq29_K_es, None, um),
        ("units-eq30-Fs", [30], "F_s (30)", S.F_s, pe.eq30_F_s, None, um),
        ("units-eq30-balance", [30], "load balance (30)", pe.eq30_balance.lhs, pe.eq30_balance.rhs,
         None, um),
        ("units-eq31", [31], "F_s(s) (31)", S.F_s, _printed_laplace(pe.eq31_F_s), None, lap),
        ("units-eq32", [32], "E(s) (32)", S.E, _printed_laplace(pe.eq32_E), None, lap),
        ("units-eq33", [33], "E(s) (33)", S.E, _printed_laplace(pe.eq33_E), None, lap),
        ("units-eq34", [34], "e_ss (34)", sp.Symbol("e_ss"), pe.eq34_e_ss, None, um),
        ("units-eq36", [36], "k3s2 = -1/(4 eps3) is a rate (1/s)", S.k3s2, pe.eq36_k3s2,
         (S.k3s2, sy.arc_gain_requirement()["kappa_min"]), um),
    ]
    for tag, sec, err, rate, eq in (("eq37", "pid_position", pe.eq37_error, pe.eq37_error_rate, 37),
                                    ("eq38", "pid_force", pe.eq38_error, pe.eq38_error_rate, 38)):
        umg, g, tau = _pid_units(sec, params)
        rows.append((f"units-{tag}", [eq], f"PID ({eq}) output is a pump speed", sp.Symbol("u"),
                     g["kp"] * err + g["ki"] * err * tau + g["kd"] * rate, None, umg))
    a, b, c, t0, w = sp.symbols("a_d b_d c_d t0_d omega_d", real=True)
    umd = dict(um)
    for sym, name in ((a, "a"), (b, "b"), (c, "c"), (t0, "t0"), (w, "omega")):
        import dataclasses as dc
        f = next(f for f in dc.fields(params.disturbance) if f.name == name)
        umd[sym] = f.metadata["unit"]
    rows.append(("units-eq39", [39], "d1 (39) with the parameter file's units", S.d1,
                 (a + b * sp.exp(-c * (S.t - t0))) * sp.sin(w * S.t), None, umd))
    return rows


def _unit_checks(params: Params) -> list[Check]:
    out = []
    try:
        rows = _units_table(params)
    except Exception as exc:  # pragma: no cover - reported as an errored check
        return [Check(id="units-table", equations=(), claim="unit checks", verdict="untestable",
                      error=f"{type(exc).__name__}: {exc}", section="units")]
    for id_, eqs, claim, lhs, rhs, corrected, um in rows:
        try:
            r = U.check_equation(lhs, rhs, um)
            derived, ev = "", r.message
            if not r.ok:
                ev = f"failing term {r.failing_term}: {r.message}"
                if corrected is not None:
                    rc = U.check_equation(corrected[0], corrected[1], um)
                    derived = _tex(sp.Eq(corrected[0], corrected[1], evaluate=False))
                    ev += f"; corrected form: {rc.message}"
            out.append(Check(id=id_, equations=tuple(eqs), claim=f"Units: {claim}.",
                             verdict="confirmed" if r.ok else "erratum",
                             printed=_tex(sp.Eq(lhs, rhs, evaluate=False)), derived=derived,
                             evidence=ev, section="units",
                             consequence="Dimensionally consistent." if r.ok else
                             "Dimensionally inconsistent: the printed relation cannot hold in any "
                             "system of units; the numbers work only in the paper's implicit SI."))
        except Exception as exc:
            out.append(Check(id=id_, equations=tuple(eqs), claim=f"Units: {claim}.",
                             verdict="untestable", section="units",
                             error=f"{type(exc).__name__}: {exc}"))
    return out
