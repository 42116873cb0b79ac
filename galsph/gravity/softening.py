"""Softened gravity between two particles: the cubic-spline kernel of GADGET-2.

Purpose
-------
The pair physics of gravity, written once (STYLE rule 2) and used by the direct summation
(:mod:`galsph.gravity.direct`) and the tree walk (:mod:`galsph.gravity.tree`).

The potential of a point mass m is that of the cubic-spline density (the SPH kernel W of
DESIGN §2.3 with support h), which is exactly Newtonian for r >= h:

    phi(r) = -G m / r                                              (r >= h),
    phi(r) = (G m / h) W2(u),   u = r / h                           (r < h),

with (Springel, Yoshida & White 2001, eq. A2; Springel 2005, eq. 4)

    W2(u) = 16/3 u^2 - 48/5 u^4 + 32/5 u^5 - 14/5                   (0 <= u < 1/2),
    W2(u) = 1/(15 u) + 32/3 u^2 - 16 u^3 + 48/5 u^4 - 32/15 u^5 - 16/5   (1/2 <= u < 1).

The softening is specified by its Plummer-equivalent length epsilon: h = 2.8 epsilon, so that
phi(0) = -G m / epsilon, as for a Plummer sphere. For a pair with different softenings the
larger support is used, h = max(h_i, h_j) (GADGET-2), which keeps the force symmetric.

The acceleration of particle i due to j is ``a_i = -G m_j f(r, h) (x_i - x_j)`` with
f = -(1/r) d(phi/(G m))/dr, i.e. f = 1/r^3 for r >= h and

    f = (1/h^3) (32/3 - 192/5 u^2 + 32 u^3)                                      (u < 1/2),
    f = (1/h^3) (64/3 - 48 u + 192/5 u^2 - 32/3 u^3 - 1/(15 u^3))                (1/2 <= u < 1).

Parameters read: none (softening lengths come from the particles / ``Gravity`` section).
"""

from __future__ import annotations

from numba import njit

#: Spline support h in units of the Plummer-equivalent softening epsilon (Springel 2005, eq. 4).
SPLINE_SUPPORT_FACTOR = 2.8


@njit(cache=True, inline="always")
def softened_force_and_potential(r, h):
    """Force factor f(r, h) and potential per unit ``G m`` of the cubic-spline softened point
    mass, ``a = -G m f r_vec`` and ``phi = G m p`` (returns ``(f, p)``).

    Springel, Yoshida & White (2001), eq. A2 and its derivative (Springel 2005, eq. 4; module
    docstring): Newtonian ``1 / r^3`` and ``-1 / r`` for ``r >= h``; ``phi(0, h) = -2.8 / h =
    -1 / epsilon``. At ``r = 0`` with ``h = 0`` both are 0 (no self-interaction). The pieces
    are written once, here.

    Parameters
    ----------
    r : float
        Pair separation (>= 0).
    h : float
        Spline support, 2.8 times the Plummer-equivalent softening (>= 0).
    """
    # Branch-free (each form finite for every r, h >= 0; the one r / h selects is kept), so
    # the loops calling it vectorise; the selected form's arithmetic is the branching one's.
    newtonian = r >= h
    r_pos = r if r > 0.0 else 1.0
    f_newton = 1.0 / (r_pos * r_pos * r_pos) if r > 0.0 else 0.0
    p_newton = -1.0 / r_pos if r > 0.0 else 0.0
    inv_h = 1.0 / (h if h > 0.0 else 1.0)
    inv_h3 = inv_h * inv_h * inv_h
    u = r * inv_h
    f_inner = inv_h3 * (10.666666666666667 + u * u * (32.0 * u - 38.4))
    p_inner = inv_h * (-2.8 + u * u * (5.333333333333333 + u * u * (6.4 * u - 9.6)))
    v = max(u, 0.5)
    f_outer = inv_h3 * (21.333333333333333 - 48.0 * v + 38.4 * v * v
                        - 10.666666666666667 * v * v * v - 0.066666666666666667 / (v * v * v))
    p_outer = inv_h * (-3.2 + 0.066666666666666667 / v
                       + v * v * (10.666666666666667
                                  + v * (-16.0 + v * (9.6 - 2.1333333333333333 * v))))
    inner = u < 0.5
    f = f_newton if newtonian else (f_inner if inner else f_outer)
    p = p_newton if newtonian else (p_inner if inner else p_outer)
    return f, p


# The tree walk's fast-math loop calls the two halves separately, each inlined with the other
# half removed as dead code: calling the pair function there instead changes how the loop is
# vectorised, and so the last bit of its sums (measured).

@njit(cache=True, inline="always")
def softened_force_factor(r, h):
    """Force factor f(r, h) of :func:`softened_force_and_potential`, ``a = -G m f r_vec``."""
    return softened_force_and_potential(r, h)[0]


@njit(cache=True, inline="always")
def softened_potential(r, h):
    """Potential per unit ``G m``, phi(r, h) / (G m), of :func:`softened_force_and_potential`."""
    return softened_force_and_potential(r, h)[1]
