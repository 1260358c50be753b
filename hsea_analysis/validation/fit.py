"""Least-squares fit of a sinusoid of known frequency (the phasor of a sampled signal)."""

from __future__ import annotations

import numpy as np

__all__ = ["fit_sine"]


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
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if t.shape != y.shape or t.ndim != 1 or t.size < 4:
        raise ValueError(f"t and y must be 1-D of the same length >= 4; got {t.shape}, {y.shape}")
    if not omega > 0:
        raise ValueError(f"omega must be > 0 rad/s; got {omega!r}")
    tc = t - t[0]
    ph = omega * tc
    X = np.stack([np.ones_like(t), np.cos(ph), np.sin(ph)], axis=1)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ coef
    # re-reference the phase from t[0] to t = 0
    p = (coef[2] + 1j * coef[1]) * np.exp(-1j * omega * t[0])
    return complex(p), float(coef[0]), float(np.sqrt(np.mean(res ** 2)))
