"""SPH kernels: normalisation by quadrature, derivatives, compact support, registry."""

import numpy as np
import pytest

from galsph.sph.kernels import KERNELS, kernel_by_name

# Independent closed forms (Dehnen & Aly 2012, Table 1; DESIGN §2.3 for the cubic spline).
CLOSED_FORMS = {
    "cubic_spline": lambda q: np.where(q <= 0.5, 8 / np.pi * (1 - 6 * q**2 + 6 * q**3),
                                       16 / np.pi * (1 - q) ** 3),
    "wendland_c2": lambda q: 21 / (2 * np.pi) * (1 - q) ** 4 * (1 + 4 * q),
    "wendland_c4": lambda q: 495 / (32 * np.pi) * (1 - q) ** 6 * (1 + 6 * q + 35 / 3 * q**2),
    "wendland_c6": lambda q: 1365 / (64 * np.pi) * (1 - q) ** 8 * (1 + 8 * q + 25 * q**2
                                                                  + 32 * q**3),
}


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_normalised_by_quadrature(name):
    kernel = KERNELS[name]
    nodes, weights = np.polynomial.legendre.leggauss(24)
    total = 0.0
    for a, b in ((0.0, 0.5), (0.5, 1.0)):  # exact for the polynomial pieces
        q = 0.5 * (b - a) * nodes + 0.5 * (b + a)
        total += 0.5 * (b - a) * np.sum(weights * 4 * np.pi * q**2 * kernel.w(q))
    # 24 Gauss-Legendre nodes integrate the pieces (degree <= 13) exactly: only round-off is
    # left (measured <= 3.3e-16), so the bound is a round-off floor
    assert abs(total - 1.0) < 1e-14


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_matches_closed_form(name):
    q = np.linspace(0.0, 0.999, 1001)
    # the same polynomial evaluated another way: round-off (measured <= 1.2e-15), a floor
    np.testing.assert_allclose(KERNELS[name].w(q), CLOSED_FORMS[name](q), rtol=1e-12,
                               atol=1e-14)


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_derivative_matches_finite_differences(name):
    kernel = KERNELS[name]
    q = np.linspace(0.003, 0.997, 997)
    q = q[np.abs(q - 0.5) > 2e-3]  # the cubic spline's second derivative jumps at 1/2
    step = 1e-6
    numeric = (kernel.w(q + step) - kernel.w(q - step)) / (2 * step)
    scale = np.abs(kernel.dw_dq(q)).max()
    # central differences of step 1e-6: truncation ~1e-12, round-off ~1e-10 (measured 0.7-1.8e-10
    # of the largest |w'|)
    np.testing.assert_allclose(kernel.dw_dq(q), numeric, rtol=0, atol=5e-10 * scale)


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_compact_support_and_positive(name):
    kernel = KERNELS[name]
    outside = np.linspace(1.0, 3.0, 201)
    assert np.all(kernel.w(outside) == 0.0) and np.all(kernel.dw_dq(outside) == 0.0)
    inside = np.linspace(0.0, 1.0, 10001)[:-1]
    assert np.all(kernel.w(inside) > 0.0)
    assert np.all(kernel.dw_dq(inside[1:]) < 0.0)  # monotonically decreasing


def test_dimensional_kernel():
    kernel = KERNELS["wendland_c4"]
    r = np.array([0.1, 0.7, 1.9, 2.5])
    h = 2.0
    # the same arithmetic (measured difference 0): rtol is a round-off floor
    np.testing.assert_allclose(kernel.W(r, h), kernel.w(r / h) / h**3, rtol=1e-15)
    np.testing.assert_allclose(kernel.dW_dr(r, h), kernel.dw_dq(r / h) / h**4, rtol=1e-15)


def test_registry():
    assert [KERNELS[n].id for n in ("cubic_spline", "wendland_c2", "wendland_c4",
                                    "wendland_c6")] == [0, 1, 2, 3]
    assert KERNELS["cubic_spline"].default_neighbours == 48
    assert KERNELS["wendland_c4"].default_neighbours == 200
    assert kernel_by_name("wendland_c2") is KERNELS["wendland_c2"]
    with pytest.raises(ValueError, match="cubic_spline, wendland_c2, wendland_c4, wendland_c6"):
        kernel_by_name("gaussian")
