"""The one sampled-data discretisation of the loops: ZOH plant, forward-Euler controller states.

As the simulator runs the law at ``dt``: at ``t_k`` the law reads the state, the pump speed
``w_k`` is held over the period (the plant is discretised exactly, zero-order hold), and the
controller states (impedance filter, integrator) advance by one forward-Euler step.  The plant
states come first (``n_plant`` of them), then the controller states; the plant rows must not
depend on the controller states, and the controller rows must not depend on ``w_p`` directly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["sample_loop", "sample_with_reference", "zoh"]

_ZOH_CACHE: dict = {}
_ZOH_CACHE_BYTES = 64 * 2**20  # bound on the memoised exponentials, in bytes
_zoh_cached_bytes = 0


def zoh(A: np.ndarray, B: np.ndarray, dt: float):
    """Batched zero-order-hold discretisation ``(Ad, Bd)`` via the block matrix exponential.

    Parameters
    ----------
    A : ndarray, shape (n, k, k)
        Continuous state matrices (leading batch axis).
    B : ndarray, shape (n, k, m)
        Continuous input matrices.
    dt : float
        Hold period [s].

    Returns
    -------
    Ad : ndarray, shape (n, k, k)
    Bd : ndarray, shape (n, k, m)
        ``expm([[A, B], [0, 0]] dt)`` split into its blocks.

    Notes
    -----
    The exponential is memoised on the bytes of the block matrix (the same plant at the same
    operating point is discretised once when only the controller's gains change, as in a
    gain search); the result is the same array of numbers either way.
    """
    global _zoh_cached_bytes
    from scipy.linalg import expm

    n, k, m = B.shape
    M = np.zeros((n, k + m, k + m))
    M[:, :k, :k] = A * dt
    M[:, :k, k:] = B * dt
    key = (M.shape, M.tobytes())
    E = _ZOH_CACHE.get(key)
    if E is None:
        E = expm(M)
        if 2 * E.nbytes <= _ZOH_CACHE_BYTES:
            while _ZOH_CACHE and _zoh_cached_bytes + 2 * E.nbytes > _ZOH_CACHE_BYTES:
                _zoh_cached_bytes -= 2 * _ZOH_CACHE.pop(next(iter(_ZOH_CACHE))).nbytes
            _ZOH_CACHE[key] = E
            _zoh_cached_bytes += 2 * E.nbytes  # the key holds M's bytes, as large as E
    return E[:, :k, :k].copy(), E[:, :k, k:].copy()


def _check_dt(dt) -> float:
    if not dt > 0:
        raise ValueError(f"dt must be > 0 s; got {dt!r}")
    return float(dt)


def sample_loop(A: np.ndarray, B: np.ndarray, dt: float, n_plant: int = 5):
    """The loop broken at ``w_p`` with the law sampled at ``dt``: ZOH plant, Euler controller.

    Parameters
    ----------
    A : ndarray, shape (n, k, k)
        Open-loop Jacobian ``J_X`` (``w_p`` held), batched; plant states first.
    B : ndarray, shape (n, k, 1)
        ``J_w``, the Jacobian with respect to the pump speed (zero in the controller rows).
    dt : float
        Sample period [s].
    n_plant : int
        Number of plant states (the rest are controller states).

    Returns
    -------
    Ad, Bd : ndarray
        Discrete ``x_{k+1} = Ad x_k + Bd w_k``: ``(Ad, Bd)[:n_plant]`` the ZOH of the plant,
        ``Ad[n_plant:] = [dt A_cx, I + dt A_cc]``, ``Bd[n_plant:] = 0``.  Closing
        ``w_k = L_X x_k`` gives the sampled closed loop.
    """
    dt = _check_dt(dt)
    _, k, _ = A.shape
    p = n_plant
    Ad, Bd = zoh(A[:, :p, :p], B[:, :p], dt)
    Aod = np.zeros_like(A)
    Aod[:, :p, :p] = Ad
    Aod[:, p:, :p] = dt * A[:, p:, :p]
    Aod[:, p:, p:] = np.eye(k - p) + dt * A[:, p:, p:]
    Bod = np.zeros_like(B)
    Bod[:, :p] = Bd
    return Aod, Bod


def sample_with_reference(J_X, J_w, J_r, L_X, L_r, dt: float, n_plant: int = 5):
    """``(M, N)`` of ``X_{k+1} = M X_k + N r_k`` for a loop (or a batch) with the law sampled at ``dt``.

    Parameters
    ----------
    J_X : ndarray, shape (k, k) or (n, k, k)
        Rate Jacobian with respect to the state, ``w_p`` held (:class:`~.loop.LinearLoop`);
        a leading axis makes a batch of ``n`` loops (every argument then has it).
    J_w : ndarray, shape (k,) or (n, k)
        Rate Jacobian with respect to ``w_p`` (zero in the controller rows).
    J_r : ndarray, shape (k, 4) or (n, k, 4)
        Rate Jacobian with respect to ``r = (F_r, F_r', F_r'', F_r''')`` (zero in the plant rows).
    L_X, L_r : ndarray, shape (k,), (4,) or (n, k), (n, 4)
        Law gradient: ``w_k = L_X X_k + L_r r_k``, held over the period.
    dt : float
        Sample period [s].
    n_plant : int
        Number of plant states.

    Returns
    -------
    M : ndarray, shape (k, k) or (n, k, k)
    N : ndarray, shape (k, 4) or (n, k, 4)
        A batch goes through one :func:`zoh` call; each loop's numbers are those of the loop
        alone.
    """
    dt = _check_dt(dt)
    J_X, J_r = np.asarray(J_X, float), np.asarray(J_r, float)
    one = J_X.ndim == 2
    if one:
        J_X, J_r = J_X[None], J_r[None]
    b = J_X.shape[0]
    J_w = np.asarray(J_w, float).reshape(b, -1, 1)
    L_X = np.asarray(L_X, float).reshape(b, 1, -1)
    L_r = np.asarray(L_r, float).reshape(b, 1, -1)
    p = n_plant
    if np.any(J_X[:, :p, p:]) or np.any(J_w[:, p:]) or np.any(J_r[:, :p]):
        raise ValueError("sampled loop: the plant rows must not depend on the controller states "
                         "or the reference, nor the controller rows on w_p")
    n = J_X.shape[1]
    Phi, Gam = zoh(J_X[:, :p, :p], J_w[:, :p], dt)
    M = np.zeros((b, n, n))
    N = np.zeros((b, n, 4))
    M[:, :p, :p] = Phi
    M[:, :p] += Gam @ L_X
    N[:, :p] = Gam @ L_r
    M[:, p:] = dt * J_X[:, p:]
    M[:, p:, p:] += np.eye(n - p)
    N[:, p:] = dt * J_r[:, p:]
    return (M[0], N[0]) if one else (M, N)
