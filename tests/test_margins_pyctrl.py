"""python-control's own margin test cases (control/tests/margin_test.py, 0.10.2) through the batch API.

Every SISO, non-FRD case of the installed margin_test.py is transcribed below with the name of
the python-control test it comes from.  Each runs through :func:`hsea_analysis.frequency.margins`
twice, as a row of one mixed batch (all cases of the same time base, any degrees, plus
batch mates) and as a batch of one, and is checked against the test's expected values with the
test's tolerances and against python-control itself in the same run.  Excluded: FRD and
(mag, phase, omega) inputs, MIMO, skewed disk margins other than the S-based one (skew 1).
"""

from __future__ import annotations

import warnings

import control as ct
import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy import inf, nan

from hsea_analysis.frequency import margins as fr_margins
from hsea_analysis.frequency.stability_margins import margins
from hsea_analysis.linear.systems import RationalBatch, StateSpaceBatch

s = ct.tf("s")
ZM = {  # margin_test.py, fixture tsys_zmoresystems
    "typem1": s / (s + 1),
    "type0": 1 / (s + 1) ** 3,
    "type1": (s + 0.1) / s / (s + 1),
    "type2": (s + 0.1) / s ** 2 / (s + 1),
    "type3": (s + 0.1) * (s + 0.1) / s ** 3 / (s + 1),
    "example21": 0.002 * (s + 0.02) * (s + 0.05) * (s + 5) * (s + 10) / (
        (s - 0.0005) * (s + 0.0001) * (s + 0.01) * (s + 0.2) * (s + 1) * (s + 100) ** 2),
}

# margin_test.py, fixture tsys: (name, system, stability_margins(sys), returnall=True)
TSYS = [
    ("tsys-tf-(s+2)/(s2+2s+3)", ct.tf([1, 2], [1, 2, 3]),
     (inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    ("tsys-tf-1/(s3+2s2+3s+4)", ct.tf([1], [1, 2, 3, 4]),
     (2., inf, 0.4170, 1.7321, nan, 1.6620),
     ([2.], [], [1.2500, 0.4170], [1.7321], [], [0.1690, 1.6620])),
    ("tsys-ss-2states", ct.ss([[1., 4.], [3., 2.]], [[1.], [-4.]], [[1., 0.]], [[0.]]),
     (inf, 147.0743, inf, nan, 2.5483, nan), ([], [147.0743], [], [], [2.5483], [])),
    ("tsys-tf-8.75(4s2+0.4s+1)/...", (8.75 * (4 * s**2 + 0.4 * s + 1))
     / ((100 * s + 1) * (s**2 + 0.22 * s + 1)) / (s**2 / 10.**2 + 2 * 0.04 * s / 10. + 1),
     (2.2716, 97.5941, 0.5591, 10.0053, 0.0850, 9.9918),
     ([2.2716], [97.5941, -157.7844, 134.7359], [1.0381, 0.5591],
      [10.0053], [0.0850, 0.9373, 1.0919], [0.4064, 9.9918])),
    ("tsys-tf-1/(1+s)", 1 / (1 + s), (inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    ("tsys-tf-3(10+s)/(2+s)", 3 * (10 + s) / (2 + s),
     (inf, inf, inf, nan, nan, nan), ([], [], [], [], [], [])),
    ("tsys-tf-0.01(10-s)/(2+s)/(1+s)", 0.01 * (10 - s) / (2 + s) / (1 + s),
     (300.0, inf, 0.9917, 5.6569, nan, 2.3171), ([300.0], [], [0.9917], [5.6569], [], [2.3171])),
]

# test_phase_crossover_frequencies: (tf args, omega_ref, gain_ref), atol 1.5e-3
PCF = [
    (([1], [1, 2, 3, 4]), [1.7325, 0.], [-0.5, 0.25]),
    (([1], [1, 1]), [0.], [1.]),
    (([2], [1, 3, 3, 1]), [1.732, 0.], [-0.25, 2.]),
    ((np.array([3, 11, 3]) * 1e-4, [1., -2.7145, 2.4562, -0.7408], .1), [1.6235, 0.],
     [-0.28598, 1.88889]),
    (([200.0], [1.0, 21.0, 20.0, 0.0]), [4.47213595, 0], [-0.47619048, inf]),
]

# test_zmore_margin: (system, K, atol, margin() = (gm, pm, wpc, wgc))
ZMORE = [
    ("typem1", 2.0, 1.5e-3, (inf, -120.0007, nan, 0.5774)),
    ("type0", 0.8, 1.5e-3, (10.0014, inf, 1.7322, nan)),
    ("type0", 2.0, 1e-2, (4.000, 67.6058, 1.7322, 0.7663)),
    ("type1", 1.0, 1e-4, (inf, 144.9032, nan, 0.3162)),
    ("type2", 1.0, 1e-4, (inf, 44.4594, nan, 0.7907)),
    ("type3", 1.0, 1.5e-3, (0.0626, 37.1748, 0.1119, 0.7951)),
    ("example21", 1.0, 1e-2, (0.0100, -14.5640, 0, 0.0022)),
    ("example21", 1000.0, 1e-2, (0.1793, 22.5215, 0.0243, 0.0630)),
    ("example21", 5000.0, 1.5e-3, (4.5596, 21.2101, 0.4385, 0.1868)),
]

# test_zmore_stability_margins: example21, K = 1, returnall, rtol = atol = 1e-3
ZMORE_ALL = ([0.01, 179.2931, 2.2798e+4, 1.5946e+07, 7.2477e+08], [-14.5640], [0.2496],
             [0, 0.0243, 0.4385, 6.8640, 84.9323], [0.0022], [0.0022])

# test_stability_margins_discrete: (num, den, dt, stability_margins of tf.sample(dt), rtol)
DISCRETE = [
    ("gh-465", [2], [1, 3, 2, 0], 1e-2,
     [2.955761, 32.398492, 0.429535, 1.403725, 0.749367, 0.923898], 1e-5),
    ("2/(s+1)^3", [2], [1, 3, 3, 1], .1, [3.4927, 65.4212, 0.5763, 1.6283, 0.76625, 1.2019], 1e-4),
    ("gh-523a", [1.1 * 4 * np.pi**2], [1, 2 * 0.2 * 2 * np.pi, 4 * np.pi**2], .05,
     [2.3842, 18.161, 0.26953, 11.712, 8.7478, 9.1504], 1e-4),
    ("gh-523b", [5e4], [1., 101., 10101., 10100., 10000.], 1e-3,
     [18.8766, 26.3564, 0.406841, 9.76358, 2.32933, 2.55986], 1e-5),
]

DISK_L = ct.tf(25, [1, 10, 10, 10])  # test_siso_disk_margin(_return_all)
DISK_OMEGA = np.logspace(-1, 2, 1001)


def _tf_rows(sys):
    return np.array(sys.num[0][0], float), np.array(sys.den[0][0], float)


def _pc(fun, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fun(*a, **k)


def _continuous_tfs():
    out = [t for _, t, *_ in TSYS if isinstance(t, ct.TransferFunction)]
    out += [ct.tf(*a) for a, *_ in PCF if len(a) == 2]
    out += [ZM[name] * K for name, K, *_ in ZMORE] + [ZM["example21"], DISK_L]
    return out


def _discrete_tfs(dt):
    """Every discrete test system sampled at ``dt``, plus the continuous ones (batch mates)."""
    out = [ct.tf(num, den).sample(dt) for _, num, den, *_ in DISCRETE]
    out += [ct.tf(*a) for a, *_ in PCF if len(a) == 3 and a[2] == dt]
    return out + [t.sample(dt) for t in (DISK_L, ZM["type0"], ct.tf([1], [1, 2, 3, 4]))]


def _batch(systems, dt=None):
    nums, dens = zip(*(_tf_rows(t) for t in systems))
    return RationalBatch.stack(nums, dens, dt)


def _row(m, i):
    """Margins of row ``i`` as python-control's (gm, pm, sm, wpc, wgc, wms) and returnall."""
    one = (m.gm[i], m.pm[i], m.sm[i], m.wpc[i], m.wgc[i], m.wms[i])
    every = (m.all_gm[i], m.all_pm[i], m.all_sm[i], m.all_wpc[i], m.all_wgc[i], m.all_wms[i])
    return np.array(one), every


def _both(sys):
    """Project margins of ``sys`` in a mixed batch and alone; asserts they agree to 1e-12."""
    if isinstance(sys, ct.StateSpace):
        mates = [ct.ss(t) for t in _continuous_tfs()[:6]]
        mats = [(x.A, x.B, x.C, x.D) for x in [sys] + mates]
        mixed = margins(StateSpaceBatch.stack(mats))
        alone = margins(StateSpaceBatch.stack(mats[:1]))
        i = 0
    else:
        pool = _continuous_tfs() if sys.dt in (0, None) else _discrete_tfs(sys.dt)
        key = [(tuple(_tf_rows(t)[0]), tuple(_tf_rows(t)[1])) for t in pool]
        k = (tuple(_tf_rows(sys)[0]), tuple(_tf_rows(sys)[1]))
        if k not in key:
            pool, key = [*pool, sys], [*key, k]
        i = key.index(k)
        dt = None if sys.dt in (0, None) else sys.dt
        mixed = margins(_batch(pool, dt))
        alone = margins(_batch([sys], dt))
    a, ea = _row(mixed, i)
    b, eb = _row(alone, 0)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
    for x, y in zip(ea, eb):
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=0)
    np.testing.assert_allclose(mixed.disk_margin[i], alone.disk_margin[0], rtol=1e-12)
    np.testing.assert_allclose(mixed.sensitivity_peak[i], alone.sensitivity_peak[0], rtol=1e-12)
    return alone


@pytest.mark.parametrize("name,sys,ref,refall", TSYS, ids=[t[0] for t in TSYS])
def test_stability_margins(name, sys, ref, refall):
    """margin_test.py::test_stability_margins (atol 1.5e-2), plain and returnall."""
    m = _both(sys)
    one, every = _row(m, 0)
    np.testing.assert_allclose(one, ref, atol=1.5e-2)
    np.testing.assert_allclose(one, _pc(ct.stability_margins, sys), rtol=1e-9, atol=1e-9)
    pc_all = _pc(ct.stability_margins, sys, returnall=True)
    for ours, want, theirs in zip(every, refall, pc_all):
        np.testing.assert_allclose(ours, np.atleast_1d(want), atol=1.5e-2)
        np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9)  # both by frequency


@pytest.mark.parametrize("name,sys,ref,refall", TSYS, ids=[t[0] for t in TSYS])
def test_margin_sys(name, sys, ref, refall):
    """margin_test.py::test_margin_sys: margin() = (gm, pm, wpc, wgc), atol 1.5e-3."""
    one, _ = _row(_both(sys), 0)
    np.testing.assert_allclose(one[[0, 1, 3, 4]], np.array(ref)[[0, 1, 3, 4]], atol=1.5e-3)
    np.testing.assert_allclose(one[[0, 1, 3, 4]], _pc(ct.margin, sys), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("tfargs,omega_ref,gain_ref", PCF)
def test_phase_crossover_frequencies(tfargs, omega_ref, gain_ref):
    """margin_test.py::test_phase_crossover_frequencies, atol 1.5e-3.

    python-control returns the crossings in root order ([w, 0]); the project by increasing
    frequency, so both sides are sorted by frequency before comparing.
    """
    sys = ct.TransferFunction(*tfargs)
    m = _both(sys)
    w, g = m.all_w_real[0], m.all_L_real[0]
    o = np.argsort(omega_ref)
    np.testing.assert_allclose(w, np.array(omega_ref)[o], atol=1.5e-3)
    np.testing.assert_allclose(g, np.array(gain_ref)[o], atol=1.5e-3)
    wp, gp = _pc(ct.phase_crossover_frequencies, sys)
    o = np.argsort(wp)
    np.testing.assert_allclose(w, wp[o], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(g, gp[o], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name,K,atol,result", ZMORE,
                         ids=[f"{z[0]}-K{z[1]:g}" for z in ZMORE])
def test_zmore_margin(name, K, atol, result):
    """margin_test.py::test_zmore_margin (type-2 gain margin inf, as python-control)."""
    sys = ZM[name] * K
    one, _ = _row(_both(sys), 0)
    np.testing.assert_allclose(one[[0, 1, 3, 4]], result, atol=atol)
    np.testing.assert_allclose(one[[0, 1, 3, 4]], _pc(ct.margin, sys), rtol=1e-9, atol=1e-9)


def test_zmore_stability_margins():
    """margin_test.py::test_zmore_stability_margins: example21 returnall, rtol = atol = 1e-3."""
    sys = ZM["example21"]
    _, every = _row(_both(sys), 0)
    pc_all = _pc(ct.stability_margins, sys, returnall=True)
    for ours, want, theirs in zip(every, ZMORE_ALL, pc_all):
        np.testing.assert_allclose(ours, want, rtol=1e-3, atol=1e-3)
        np.testing.assert_allclose(ours, theirs, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("name,num,den,dt,ref,rtol", DISCRETE, ids=[d[0] for d in DISCRETE])
def test_stability_margins_discrete(name, num, den, dt, ref, rtol):
    """margin_test.py::test_stability_margins_discrete, the test's rtol.

    python-control falls back to its interpolated 'frd' method for three of the four; the
    project refines the exact response, so the comparison with the live python-control run
    is at the test's rtol, and the project's values are re-checked as exact crossovers.
    """
    sys = ct.tf(num, den).sample(dt)
    one, _ = _row(_both(sys), 0)
    np.testing.assert_allclose(one, ref, rtol=rtol)
    np.testing.assert_allclose(one, _pc(ct.stability_margins, sys), rtol=rtol)
    gm, _, sm, wpc, wgc, wms = one
    mp.mp.dps = 40
    z = [mp.exp(mp.mpc(0, 1) * mp.mpf(float(w)) * mp.mpf(dt)) for w in (wpc, wgc, wms)]
    L = [complex(mp.polyval([mp.mpf(float(c)) for c in sys.num[0][0]], x)
                 / mp.polyval([mp.mpf(float(c)) for c in sys.den[0][0]], x)) for x in z]
    # an independent 40-digit evaluation of the same coefficients: the frequencies are true
    # crossovers with the reported margins, to the double-precision Horner error of these
    # z-polynomials (poles within dt of z = 1 make it 1e-9 for gh-523b)
    assert abs(L[0].imag) < 1e-8 * abs(L[0]) and abs(1 / abs(L[0]) - gm) < 1e-8 * gm
    assert abs(abs(L[1]) - 1) < 1e-8
    assert abs(abs(1 + L[2]) - sm) < 1e-8 * sm


def _disk_dense():
    """Closed-form-free reference: |S - 1/2| on a dense log grid, refined by golden section."""
    w = np.logspace(-1, 2, 200001)
    L = DISK_L(1j * w)
    f = np.abs(1 - L) / (2 * np.abs(1 + L))
    i = int(np.argmax(f))
    a, b = w[i - 1], w[i + 1]
    g = lambda x: -abs(1 - DISK_L(1j * x)) / (2 * abs(1 + DISK_L(1j * x)))
    for _ in range(80):
        c, d = b - (b - a) / 1.618033988749895, a + (b - a) / 1.618033988749895
        a, b = (a, d) if g(c) < g(d) else (c, b)
    return 0.5 * (a + b), 1 / -g(0.5 * (a + b))


def test_siso_disk_margin():
    """margin_test.py::test_siso_disk_margin: DM 0.46, DGM 4.05 dB, DPM 25.8 deg (atol 0.1);
    the S-based (skew 1) disk margin 1/max|S| equals the stability margin (atol 0.01)."""
    m = _both(DISK_L)
    dm, dgm, dpm = m.disk_margin[0], m.disk_gain_margin_db[0], m.disk_phase_margin_deg[0]
    np.testing.assert_allclose([dm, dgm, dpm], [0.46, 4.05, 25.8], atol=0.1)
    np.testing.assert_allclose([dm, dgm, dpm],
                               _pc(ct.disk_margins, DISK_L, DISK_OMEGA, skew=0.0), atol=0.1)
    np.testing.assert_allclose(1 / m.sensitivity_peak[0], m.sm[0], atol=0.01)
    np.testing.assert_allclose(1 / m.sensitivity_peak[0],
                               _pc(ct.disk_margins, DISK_L, DISK_OMEGA, skew=1.0)[0], atol=0.01)
    _, alpha = _disk_dense()
    np.testing.assert_allclose(dm, alpha, rtol=1e-9)


def test_siso_disk_margin_return_all():
    """margin_test.py::test_siso_disk_margin_return_all: peak at 1.94 rad/s (atol 0.01).

    Grid artefact: python-control's 1.94 is the nearest of its 1001 log points (spacing 0.7 %,
    0.013 rad/s there); the exact peak is at 1.9525 rad/s, 0.0125 from 1.94.  The project refines
    the peak, so its frequency is checked against the dense-grid golden-section reference, and
    python-control's grid value against the project's within one grid step.
    """
    m = _both(DISK_L)
    w_ref, _ = _disk_dense()
    np.testing.assert_allclose(m.w_disk[0], w_ref, rtol=1e-7)
    dm = _pc(ct.disk_margins, DISK_L, DISK_OMEGA, skew=0.0, returnall=True)[0]
    w_pc = DISK_OMEGA[np.argmin(dm)]
    assert abs(w_pc - m.w_disk[0]) <= w_pc * (DISK_OMEGA[1] / DISK_OMEGA[0] - 1)
    np.testing.assert_allclose([m.disk_margin[0], m.disk_gain_margin_db[0],
                                m.disk_phase_margin_deg[0]], [0.46, 4.05, 25.8], atol=0.1)
    # the grid minimum can only over-estimate the exact infimum, by at most its grid spacing
    assert m.disk_margin[0] <= min(dm) and min(dm) - m.disk_margin[0] < 1e-3 * min(dm)


# ------------------------------------------------------------------- band edges and conventions


def test_discrete_phase_crossover_at_nyquist():
    """A phase crossover exactly at w = pi/dt has gm = 1/|L(-1)| (python-control misses it)."""
    # L(z) = -0.2/(z (z + 0.5)), L(-1) = -0.4; L(z) = 0.4 z/(z^2 - 0.25), L(-1) = -0.533
    dt = 0.01
    rows = [([-0.2], [1.0, 0.5, 0.0]), ([0.4, 0.0], [1.0, 0.0, -0.25])]
    b = RationalBatch.stack(*zip(*rows), dt=dt)
    m = margins(b)
    for i, (num, den) in enumerate(rows):
        L_m1 = np.polyval(num, -1.0) / np.polyval(den, -1.0)
        assert L_m1 < 0
        assert m.wpc[i] == pytest.approx(np.pi / dt, rel=1e-15)
        assert m.gm[i] == pytest.approx(1 / abs(L_m1), rel=1e-14)


def test_continuous_phase_crossover_at_infinity():
    """A biproper loop with L(inf) < 0 meets the negative real axis at w = inf: gm = 1/|D|."""
    L = ct.tf([-0.5, -1.0], [1.0, 3.0])  # L(0) = -1/3, L(inf) = -0.5
    m = margins(RationalBatch.stack([L.num[0][0]], [L.den[0][0]]))
    assert m.gm[0] == pytest.approx(2.0, rel=1e-15) and np.isinf(m.wpc[0])
    assert m.n_phase_crossovers[0] == 2  # w = 0 (gm 3) and w = inf (gm 2)


def test_frequency_reexports_margins():
    assert fr_margins is margins


# ------------------------------------------------------------------- property tests


def _mp_margins(num, den):
    """(gm, pm, sm) of a continuous loop by python-control's polynomial method in mpmath (60 digits)."""
    mp.mp.dps = 60
    j = mp.mpc(0, 1)

    def iw(c):  # coefficients in w of c(j w), highest power first
        d = len(c) - 1
        return [mp.mpf(float(x)) * j ** (d - k) for k, x in enumerate(c)]

    def mul(a, b):
        out = [mp.mpc(0)] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for k, y in enumerate(b):
                out[i + k] += x * y
        return out

    def sub(a, b):
        n = max(len(a), len(b))
        a = [mp.mpc(0)] * (n - len(a)) + a
        b = [mp.mpc(0)] * (n - len(b)) + b
        return [x - y for x, y in zip(a, b)]

    def conj(a):
        return [mp.conj(x) for x in a]

    def real_roots(p):
        p = [x for x in p]
        while p and abs(p[0]) < mp.mpf(10) ** -50:
            p = p[1:]
        if len(p) < 2:
            return []
        r = mp.polyroots(p, maxsteps=400, extraprec=400)
        return [mp.re(x) for x in r if abs(mp.im(x)) < mp.mpf(10) ** -25 and mp.re(x) > 0]

    N, D = iw(num), iw(den)
    Lw = lambda w: mp.polyval([mp.mpf(float(x)) for x in num], j * w) / mp.polyval(
        [mp.mpf(float(x)) for x in den], j * w)
    im = [mp.im(x) for x in mul(N, conj(D))]
    wpc = real_roots(im) + [mp.mpf(0)]
    gms = []
    for w in wpc:
        try:
            L = Lw(w)
        except ZeroDivisionError:
            continue
        if mp.re(L) <= 0:
            gms.append(mp.inf if L == 0 else 1 / abs(L))
    fin = [g for g in gms if mp.isfinite(g)]
    gm = min(fin, key=lambda g: abs(mp.log(g))) if fin else mp.inf
    wgc = real_roots([mp.re(x) for x in sub(mul(N, conj(N)), mul(D, conj(D)))])
    pms = [(mp.degrees(mp.arg(Lw(w))) % 360) - 180 for w in wgc]
    pm = min(pms, key=abs) if pms else mp.inf
    NpD = sub(N, [-x for x in D])  # N + D
    A = [mp.re(x) for x in mul(NpD, conj(NpD))]
    B = [mp.re(x) for x in mul(D, conj(D))]

    def der(p):
        n = len(p) - 1
        return [c * (n - k) for k, c in enumerate(p[:-1])]

    crit = [mp.re(x) for x in sub(mul(der(A), B), mul(der(B), A))]
    sms = []
    for w in real_roots(crit):
        f = lambda x: abs(1 + Lw(x))
        h = w * mp.mpf(10) ** -12
        if f(w) < f(w - h) and f(w) < f(w + h):
            sms.append(f(w))
    sm = min(sms) if sms else mp.inf
    return float(gm), float(pm), float(sm)


@st.composite
def _loops(draw):
    """Random real-rational loops up to 8th order: lightly damped pairs, RHP zeros, integrators."""
    def factor(kind_max):
        kind = draw(st.integers(0, kind_max))
        w = 10 ** draw(st.floats(-1.5, 1.5))
        if kind == 0:  # real root, either half plane
            return [1.0, w * draw(st.sampled_from([1.0, 1.0, -1.0]))]
        z = draw(st.sampled_from([0.005, 0.02, 0.1, 0.4, 0.8, -0.05]))  # lightly damped / RHP
        return [1.0, 2 * z * w, w * w]

    den, num = [1.0], [1.0]
    for _ in range(draw(st.integers(1, 4))):
        den = np.polymul(den, factor(1))
    n_int = draw(st.integers(0, 2))
    den = np.polymul(den, [1.0] + [0.0] * n_int)
    den = den[:9] if len(den) > 9 else den
    for _ in range(draw(st.integers(0, len(den) - 2))):
        f = factor(1)
        if len(num) + len(f) - 1 < len(den):
            num = np.polymul(num, f)
    k = 10 ** draw(st.floats(-1.5, 2.0)) * draw(st.sampled_from([1.0, -1.0]))
    return np.asarray(num, float) * k, np.asarray(den, float)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_loops(), min_size=2, max_size=5), st.integers(0, 4))
def test_row_independent_of_batch_and_agrees(loops, pick):
    """A row's margins are the same (1e-12) whatever its batch mates; they agree with
    python-control or, where the two disagree, with the 60-digit mpmath reference."""
    i = pick % len(loops)
    num, den = loops[i]
    mixed = margins(RationalBatch.stack(*zip(*loops)))
    alone = margins(RationalBatch.stack([num], [den]))
    a, _ = _row(mixed, i)
    b, _ = _row(alone, 0)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
    np.testing.assert_allclose(mixed.disk_margin[i], alone.disk_margin[0], rtol=1e-12)
    ours = b[:3]
    ref = np.array(_pc(ct.stability_margins, ct.tf(num, den)))[:3]
    if not np.allclose(ours, ref, rtol=1e-7, atol=1e-10, equal_nan=True):
        exact = _mp_margins(num, den)
        np.testing.assert_allclose(ours, exact, rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize("K, a", [(1.0, 1.0), (2.0, 1.0), (1.0, 2.0), (3.0, 0.5)])
def test_crossover_at_a_grid_point_of_a_cancelled_pair(K, a):
    """L = K (s + a) / (s (s + a)) = K/s: |L| = 1 at w = K, pm = 90 deg (closed form). The
    pole-zero pair puts grid points at w = a (1 + offsets), so for K = a or K = 2a the crossover
    is exactly on the grid (found by hypothesis: it was missed, pm = inf)."""
    m = margins(RationalBatch.stack([np.array([K, K * a])], [np.array([1.0, a, 0.0])]))
    assert m.n_gain_crossovers[0] == 1
    np.testing.assert_allclose([m.pm[0], m.wgc[0]], [90.0, K], rtol=1e-9)
    assert m.gm[0] == np.inf


@pytest.mark.parametrize("K", [1.0, 4.0])
def test_real_loop_over_a_band_has_no_phase_crossover(K):
    """L = K (s + 1) / (s^2 (s + 1)) = K/s^2 is real and negative for every w: python-control
    (and the 60-digit reference) report no phase crossover (gm = inf); rounding noise in
    Im L must not create one. |L| = 1 at w = sqrt(K), pm = 0 (closed form)."""
    m = margins(RationalBatch.stack([np.array([K, K])], [np.array([1.0, 1.0, 0.0, 0.0])]))
    assert m.gm[0] == np.inf and m.n_phase_crossovers[0] == 0
    np.testing.assert_allclose(m.wgc[0], np.sqrt(K), rtol=1e-9)
    assert abs(m.pm[0]) < 1e-7


def test_minimum_of_one_plus_L_beside_a_pole_zero_pair_one_ulp_apart():
    """Found by the property test above: a zero at -1 and a pole at -(1 + 4e-16) put two grid
    points an ulp apart, and the minimum of |1 + L| just left of them was bracketed on the
    wrong side and lost (sm = inf). Against the 60-digit reference and python-control."""
    num = np.array([-0.6383597830945295, -0.8736457976393124, -0.3707883355576431,
                    -0.1355023210128602])
    den = np.array([1.0, 1.050788129549991, 1.6629344440416538, 1.6121463144916628, 0.0, 0.0])
    m = margins(RationalBatch.stack([num], [den]))
    exact = _mp_margins(num, den)
    np.testing.assert_allclose([m.gm[0], m.pm[0], m.sm[0]], exact, rtol=1e-7, atol=1e-10)
    ref = _pc(ct.stability_margins, ct.tf(num, den))
    np.testing.assert_allclose(m.wms[0], ref[5], rtol=1e-7)
