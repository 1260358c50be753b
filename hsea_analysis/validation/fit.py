"""Least-squares fit of a sinusoid of known frequency (the phasor of a sampled signal)."""

from __future__ import annotations

import numpy as np

__all__ = ["fit_sine", "fit_sines"]


def fit_sine(t, y, omega: float):
    """Least-squares fit ``y ~ c0 + a cos(omega t) + b sin(omega t)``.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    y : array_like
        Samples (any unit).
    omega : float
        Known angular frequency [rad/s].

    Returns
    -------
    phasor : complex
        ``b + j a``: ``y ~ c0 + |phasor| sin(omega t + angle(phasor))``.
    offset : float
        ``c0``.
    rms_residual : float
        RMS of the fit residual (unit of ``y``).

    Notes
    -----
    Over an integer number of periods of uniformly spaced samples the three regressors are
    orthogonal, so the fit is the discrete Fourier coefficient at ``omega``; the least-squares
    form also holds on any window.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 2 * np.pi, 1001)
    >>> p, c0, _ = fit_sine(t, 1.5 + 2 * np.sin(t + 0.3), 1.0)
    >>> round(abs(p), 12), round(float(np.angle(p)), 12), round(c0, 12)
    (2.0, 0.3, 1.5)
    """
    return fit_sines(t, np.asarray(y, float)[:, None], omega)[0]


def fit_sines(t, Y, omega: float) -> list:
    """:func:`fit_sine` of each column of ``Y`` (shape ``(len(t), k)``) on the same samples.

    The regressors are built once; each column is fitted on its own, exactly as
    :func:`fit_sine` fits it.

    Returns
    -------
    list of (complex, float, float)
        ``(phasor, offset, rms_residual)`` per column.
    """
    t = np.asarray(t, float)
    Y = np.asarray(Y, float)
    if Y.ndim != 2 or t.ndim != 1 or t.shape[0] != Y.shape[0] or t.size < 4:
        raise ValueError(f"t and y must be 1-D of the same length >= 4; got {t.shape}, "
                         f"{Y.shape[:1] if Y.ndim == 2 and Y.shape[1] == 1 else Y.shape}")
    if not omega > 0:
        raise ValueError(f"omega must be > 0 rad/s; got {omega!r}")
    tc = t - t[0]
    ph = omega * tc
    X = np.stack([np.ones_like(t), np.cos(ph), np.sin(ph)], axis=1)
    # re-reference the phase from t[0] to t = 0
    rot = np.exp(-1j * omega * t[0])
    out = []
    for j in range(Y.shape[1]):
        y = np.ascontiguousarray(Y[:, j])
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        res = y - X @ coef
        p = (coef[2] + 1j * coef[1]) * rot
        out.append((complex(p), float(coef[0]), float(np.sqrt(np.mean(res ** 2)))))
    return out
