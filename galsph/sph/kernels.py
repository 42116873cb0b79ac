"""SPH smoothing kernels as coefficient tables with one evaluator.

Purpose
-------
The 3D kernels of galsph's SPH (DESIGN §2.3): the cubic spline and the Wendland C2, C4 and C6
functions (Dehnen & Aly 2012, Table 1). Every kernel has compact support radius ``h``
(GADGET convention: W = 0 for r >= h) and is written as ``W(r, h) = w(q) / h^3``, q = r / h.

Each kernel is *data*: at most two pieces, piece ``k`` valid for ``q <= q_k`` (the last
piece ends at q = 1), of the form

    w(q) = (1 - q)^p_k * (c_k0 + c_k1 q + c_k2 q^2 + c_k3 q^3),

with the 3D normalisation folded into the ``c``. The factored ``(1 - q)^p`` keeps w exactly
positive and accurate near the edge of the support (the expanded monomial form of Wendland C6
loses ~8 digits to cancellation there). One evaluator, :func:`kernel_w_dw`, reads the table row
of the kernel chosen by an integer id (STYLE: kernels are data; jit code never receives
functions).

==============  ===  ==========================================  =========  =================
name            id   w(q) (0 <= q < 1)                           neighbours  source of default
==============  ===  ==========================================  =========  =================
cubic_spline    0    8/pi {1 - 6q^2 + 6q^3 (q <= 1/2);           48          SWIFT eta = 1.2348
                     2 (1 - q)^3}                                           (4pi/3 (1.825742 eta)^3)
wendland_c2     1    21/(2 pi) (1-q)^4 (1 + 4q)                  100         Dehnen & Aly 2012 §4
wendland_c4     2    495/(32 pi) (1-q)^6 (1 + 6q + 35/3 q^2)     200         Dehnen & Aly 2012 §4
wendland_c6     3    1365/(64 pi) (1-q)^8 (1 + 8q + 25q^2 + 32q^3) 295       Dehnen & Aly 2012 §4
==============  ===  ==========================================  =========  =================

No Dehnen & Aly (2012, eq. 18) self-contribution correction is applied: the density includes
the full self term m_i W(0, h_i) for every kernel.

References
----------
Monaghan & Lattanzio (1985), A&A 149, 135 (cubic spline); Wendland (1995), Adv. Comput. Math.
4, 389; Dehnen & Aly (2012), MNRAS 425, 1068, Table 1 (3D normalisations, neighbour numbers);
Springel (2005), MNRAS 364, 1105, eq. 4 (support-radius convention).

Parameters read
---------------
``SPH: kernel`` (by name, resolved once with :func:`kernel_by_name`), ``SPH: neighbours``
(default :attr:`Kernel.default_neighbours`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

#: Fast-math flags for the pair loops. Not ``nnan`` / ``ninf``: open boundaries use an
#: infinite box size in the periodic wrap. Not ``reassoc``: vectorised reductions over a list
#: whose length depends on the target's group (its candidates, or those within the group's
#: radius) would put a neighbour in another SIMD lane when other particles are active, so an
#: active subset would differ from an all-active call in the last bit. The sums over a list of
#: exactly a target's neighbours (the final density sums, the force pairs) do take
#: ``reassoc``: :data:`galsph.sph.density.SUMS_FASTMATH`.
FASTMATH = {"nsz", "arcp", "contract", "afn"}

_PI = np.pi
# Table layout, one row per kernel id:
#   _BREAK[id]      end of piece 0 (q <= _BREAK uses piece 0, else piece 1); 1.0: one piece
#   _POWER[id, k]   exponent p_k of (1 - q)
#   _COEFF[id, k]   c_k0 .. c_k3 (normalisation included)
_BREAK = np.array([0.5, 1.0, 1.0, 1.0])
_POWER = np.array([[0, 3], [4, 4], [6, 6], [8, 8]], dtype=np.int64)
_COEFF = np.array([
    [[8.0 / _PI, 0.0, -48.0 / _PI, 48.0 / _PI], [16.0 / _PI, 0.0, 0.0, 0.0]],
    [[21.0 / (2 * _PI) * c for c in (1.0, 4.0, 0.0, 0.0)]] * 2,
    [[495.0 / (32 * _PI) * c for c in (1.0, 6.0, 35.0 / 3.0, 0.0)]] * 2,
    [[1365.0 / (64 * _PI) * c for c in (1.0, 8.0, 25.0, 32.0)]] * 2,
])


class Kernel(NamedTuple):
    """One SPH kernel of the registry :data:`KERNELS`.

    Attributes
    ----------
    id : int
        Integer id passed to the numba code (row of the coefficient table).
    name : str
        Registry name (``SPH: kernel``).
    default_neighbours : float
        Default number of neighbours within the support, N_ngb = (4 pi / 3) h^3 n.
    neighbours_source : str
        Where the default comes from.
    """

    id: int
    name: str
    default_neighbours: float
    neighbours_source: str

    def w(self, q):
        """Dimensionless kernel w(q) (array in, array out; 0 for q >= 1)."""
        return kernel_values(self.id, q)[0]

    def dw_dq(self, q):
        """Derivative dw/dq (array in, array out; 0 for q >= 1)."""
        return kernel_values(self.id, q)[1]

    def W(self, r, h):  # noqa: N802 (the physics symbol)
        """Kernel W(r, h) = w(r/h) / h^3."""
        h = np.asarray(h, dtype=np.float64)
        return self.w(np.asarray(r, dtype=np.float64) / h) / h**3

    def dW_dr(self, r, h):  # noqa: N802
        """Radial derivative dW/dr = w'(r/h) / h^4."""
        h = np.asarray(h, dtype=np.float64)
        return self.dw_dq(np.asarray(r, dtype=np.float64) / h) / h**4


KERNELS = {
    "cubic_spline": Kernel(0, "cubic_spline", 48.0,
                           "SWIFT eta = 1.2348 (4pi/3 (1.825742 eta)^3 = 48.0); GADGET-2: 32-64"),
    "wendland_c2": Kernel(1, "wendland_c2", 100.0, "Dehnen & Aly 2012 §4 (~100)"),
    "wendland_c4": Kernel(2, "wendland_c4", 200.0, "Dehnen & Aly 2012 §4 (~200)"),
    "wendland_c6": Kernel(3, "wendland_c6", 295.0, "Dehnen & Aly 2012 §4 (~295)"),
}


def kernel_by_name(name) -> Kernel:
    """The :class:`Kernel` registered as ``name``.

    Raises
    ------
    ValueError
        If ``name`` is not a registered kernel; the message lists the options.
    """
    try:
        return KERNELS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown SPH kernel {name!r}; options: {', '.join(KERNELS)}") from None


@njit(cache=True, inline="always")
def kernel_row(kernel_id):
    """The table row of kernel ``kernel_id`` as one tuple of floats, for :func:`kernel_eval`.

    ``(break, then per piece: p, the bits 1, 2, 4 of p - 1, c0, c1, c2, c3)``. A loop that
    takes the row once before it holds the kernel in registers: table loads inside a loop
    body stop LLVM from vectorising it (measured: "too many memory checks")."""
    p0 = _POWER[kernel_id, 0]
    p1 = _POWER[kernel_id, 1]
    e0 = p0 - 1
    e1 = p1 - 1
    return (_BREAK[kernel_id],
            float(p0), float(e0 & 1), float((e0 >> 1) & 1), float((e0 >> 2) & 1),
            _COEFF[kernel_id, 0, 0], _COEFF[kernel_id, 0, 1], _COEFF[kernel_id, 0, 2],
            _COEFF[kernel_id, 0, 3],
            float(p1), float(e1 & 1), float((e1 >> 1) & 1), float((e1 >> 2) & 1),
            _COEFF[kernel_id, 1, 0], _COEFF[kernel_id, 1, 1], _COEFF[kernel_id, 1, 2],
            _COEFF[kernel_id, 1, 3])


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def kernel_eval(row, q):
    """Dimensionless kernel w(q) and dw/dq from a :func:`kernel_row` (0 for q >= 1).

    With t = 1 - q and P the piece's cubic: w = t^p P(q), dw/dq = t^(p-1) [t P'(q) - p P(q)]
    (Dehnen & Aly 2012, Table 1, in factored form; module docstring). Branch-free (the
    piece and the powers of t are selected, t^(p-1) = t^(bit 1) (t^2)^(bit 2) (t^4)^(bit 4),
    exponent <= 7), so pair loops calling it vectorise.
    """
    upper = q > row[0]
    p = row[9] if upper else row[1]
    bit1 = row[10] if upper else row[2]
    bit2 = row[11] if upper else row[3]
    bit4 = row[12] if upper else row[4]
    c0 = row[13] if upper else row[5]
    c1 = row[14] if upper else row[6]
    c2 = row[15] if upper else row[7]
    c3 = row[16] if upper else row[8]
    poly = ((c3 * q + c2) * q + c1) * q + c0
    dpoly = (3.0 * c3 * q + 2.0 * c2) * q + c1
    t = 1.0 - q
    t2 = t * t
    t_pm1 = ((t if bit1 != 0.0 else 1.0) * (t2 if bit2 != 0.0 else 1.0)
             * (t2 * t2 if bit4 != 0.0 else 1.0))
    w = poly if p == 0.0 else t_pm1 * t * poly
    dw = dpoly if p == 0.0 else t_pm1 * (t * dpoly - p * poly)
    inside = q < 1.0
    return (w if inside else 0.0), (dw if inside else 0.0)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def kernel_w_dw(kernel_id, q):
    """Dimensionless kernel w(q) and dw/dq of kernel ``kernel_id`` (0 for q >= 1); the
    scalar form of :func:`kernel_eval`."""
    return kernel_eval(kernel_row(kernel_id), q)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def kernel_dw_dr_row(row, r, h):
    """Radial kernel derivative dW/dr (r, h) = w'(r/h) / h^4 from a :func:`kernel_row`;
    0 for r >= h."""
    inv_h = 1.0 / h
    _, dw = kernel_eval(row, r * inv_h)
    inv_h2 = inv_h * inv_h
    return dw * inv_h2 * inv_h2


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def kernel_dw_dr(kernel_id, r, h):
    """Radial kernel derivative dW/dr (r, h) = w'(r/h) / h^4; 0 for r >= h.

    The gradient is grad_i W_ij = (r_ij / |r_ij|) dW/dr (Springel 2005, eq. 7); the density
    pass (div v, curl v) and the force pass both use this definition
    (:func:`kernel_dw_dr_row`)."""
    return kernel_dw_dr_row(kernel_row(kernel_id), r, h)


@njit(cache=True, parallel=True)
def _kernel_values(kernel_id, q):
    """w(q) and dw/dq for a 1-d array of q, in parallel."""
    row = kernel_row(kernel_id)
    w = np.empty(q.shape[0])
    dw = np.empty(q.shape[0])
    for k in prange(q.shape[0]):
        w[k], dw[k] = kernel_eval(row, q[k])
    return w, dw


def kernel_values(kernel_id, q):
    """w(q) and dw/dq of kernel ``kernel_id`` for array_like ``q`` (same shape out).

    Parameters
    ----------
    kernel_id : int
        :attr:`Kernel.id`.
    q : array_like of float
        r / h (any shape).

    Returns
    -------
    w, dw_dq : ndarray
    """
    q = np.asarray(q, dtype=np.float64)
    w, dw = _kernel_values(int(kernel_id), np.ascontiguousarray(q.ravel()))
    return w.reshape(q.shape), dw.reshape(q.shape)
