"""Linear growth rate of the Kelvin-Helmholtz instability on smooth, periodic shear profiles.

Purpose
-------
The reference of :mod:`galsph.scenes.kelvin_helmholtz`: the growth rate sigma of the fastest
mode of wavenumber k on McNally et al. (2012)'s profiles rho(y), U(y) at uniform pressure P,
from the linearised compressible Euler equations (ideal gas, adiabatic, no gravity). With
perturbations ~ f(y) exp(i (k x - omega t)) and U' = dU/dy::

    omega u = k U u - i U' v + (k / rho) p,
    omega v = k U v - (i / rho) dp/dy,
    omega p = gamma P k u + k U p - i gamma P dv/dy,

(u, v the x and y velocity, p the pressure perturbation; the density perturbation decouples
because P is uniform). On the periodic y interval [0, 1) d/dy is the Fourier spectral
differentiation matrix of N points, the 3N x 3N matrix is diagonalised (``scipy.linalg``),
and sigma = max Im(omega). McNally et al. give no growth rate; Berlok & Pfrommer (2019) solve
the same linear problem (with tanh profiles) and show such rates match converged simulations.

Checks (``tests/test_references.py``): the rate converges with N (McNally's profile, k = 4
pi: 2.8317, 2.8319 at N = 256, 512), and the incompressible, uniform-density tanh layer gives
Michalke (1964)'s fastest mode, 0.1897 U0 / delta at k delta = 0.4446, to 2e-5. The fastest
mode of two layers comes in a pair (2.807 and 2.832 here: the layers' modes in and out of
phase).

References
----------
McNally, Lyra & Passy (2012), ApJS 201, 18; Berlok & Pfrommer (2019), MNRAS 485, 908;
Michalke (1964), J. Fluid Mech. 19, 543; Drazin & Reid (2004), Hydrodynamic Stability, §31;
Trefethen (2000),
Spectral Methods in MATLAB, ch. 3 (the periodic differentiation matrix).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigvals, expm, toeplitz


def periodic_derivative_matrix(n: int, length: float = 1.0) -> np.ndarray:
    """The Fourier spectral d/dy on ``n`` (even) equispaced points of a periodic interval."""
    if n < 4 or n % 2:
        raise ValueError(f"the spectral derivative needs an even number of points >= 4, got {n}")
    j = np.arange(1, n)
    column = np.concatenate([[0.0], 0.5 * (-1.0) ** j / np.tan(j * np.pi / n)])
    row = np.concatenate([[0.0], column[:0:-1]])
    return toeplitz(column, row) * (2.0 * np.pi / length)


def linear_operator(density, velocity, pressure: float, gamma: float, wavenumber: float,
                    n: int):
    """The grid y and the 3N x 3N matrix of the module docstring (omega x = matrix x for
    x = (u, v, p) on the grid)."""
    y = np.arange(n) / n
    rho = np.asarray(density(y), dtype=np.float64)
    shear = np.asarray(velocity(y), dtype=np.float64)
    d = periodic_derivative_matrix(n)
    k = float(wavenumber)
    zero = np.zeros((n, n))
    doppler = np.diag(k * shear)
    return y, np.block([
        [doppler, np.diag(-1j * (d @ shear)), np.diag(k / rho)],
        [zero, doppler, -1j * d / rho[:, None]],
        [gamma * pressure * k * np.eye(n), -1j * gamma * pressure * d, doppler]])


def growth_rates(density, velocity, pressure: float, gamma: float, wavenumber: float,
                 n: int = 512) -> np.ndarray:
    """Im(omega) of every eigenmode of wavenumber ``wavenumber``, largest last.

    Parameters
    ----------
    density, velocity : callable
        rho(y) and U(y) on [0, 1), periodic.
    pressure, gamma : float
        The uniform pressure and the adiabatic index.
    wavenumber : float
        k of the mode along the flow.
    n : int
        Grid points in y.
    """
    _, matrix = linear_operator(density, velocity, pressure, gamma, wavenumber, n)
    return np.sort(eigvals(matrix).imag)


def growth_rate(density, velocity, pressure: float, gamma: float, wavenumber: float,
                n: int = 512) -> float:
    """sigma, the growth rate of the fastest mode (:func:`growth_rates`)."""
    return float(growth_rates(density, velocity, pressure, gamma, wavenumber, n)[-1])


def linear_mode_amplitude(density, velocity, pressure: float, gamma: float, wavenumber: float,
                          seed: float, weight, times, n: int = 256) -> np.ndarray:
    """McNally et al.'s mode amplitude M(t) of the linear evolution of the seeded flow.

    The seed is v_y = ``seed`` sin(k x) at every y (u = p = 0), i.e. v(y) = -i seed; the
    linear state is advanced exactly, x(t + dt) = exp(-i matrix dt) x(t) (``scipy.linalg.expm``
    over the gaps between ``times``, which must be increasing from 0), which holds every
    mode of the seed, the transient of those that decay as well as the growing pair. With v_y =
    Re(v(y, t) e^(i k x)), McNally et al.'s sums over particles become
    M(t) = |int v(y, t) E(y) dy| / int E(y) dy, E = ``weight(y)``; M(0) = ``seed``.
    Valid while the flow is linear (M << the shear 1; by M ~ 0.1 the billows roll up).
    """
    times = np.asarray(times, dtype=np.float64)
    if times.size == 0 or times[0] != 0.0 or np.any(np.diff(times) <= 0):
        raise ValueError("times must increase from 0")
    y, matrix = linear_operator(density, velocity, pressure, gamma, wavenumber, n)
    e = np.asarray(weight(y), dtype=np.float64)
    state = np.zeros(3 * n, dtype=np.complex128)
    state[n:2 * n] = -1j * seed
    steps = {}
    amplitude = np.empty(times.size)
    for i, t in enumerate(times):
        if i:
            gap = round(float(t - times[i - 1]), 12)
            if gap not in steps:
                steps[gap] = expm(-1j * matrix * gap)
            state = steps[gap] @ state
        amplitude[i] = abs(np.sum(state[n:2 * n] * e)) / np.sum(e)
    return amplitude
