"""Exact reference solutions: the Riemann problem, the Sedov-Taylor blast and the Noh implosion.

Ladder: published values (Toro's Table 4.3 star states; Sedov's xi0 and Kamm & Timmes' energy
constants) -> the conservation laws the solutions must satisfy (Rankine-Hugoniot fluxes across
every shock, isentropic self-similar rarefactions, the Euler equations by finite differences
for Sedov, mass and energy budgets for Noh) -> symmetries and errors. The whole file takes ~1 s.

Tolerances: against published values, the printed digits' rounding (or 3x the measured offset
where that is larger); the closed-form identities (fluxes, invariants, budgets by exact
quadrature, symmetries) hold to round-off, measured 1e-16..1e-14, so their 1e-12..1e-14 bounds
are round-off floors, not 3x a physics error.
"""

import math

import numpy as np
import pytest

from galsph.references.noh import noh_post_shock_density, noh_shock_radius, noh_solution
from galsph.references.riemann import solve_riemann
from galsph.references.sedov import GEOMETRY_FACTOR, SedovSolution

GAMMA_TORO = 1.4

# Toro (2009), Table 4.1 (initial states rho, u, p left | right) and Table 4.3 (exact p*, u*,
# rho*_L, rho*_R), printed there to the digits kept here. Test 1 is Sod's shock tube.
TORO_TESTS = {
    1: ((1.0, 0.0, 1.0, 0.125, 0.0, 0.1), ("0.30313", "0.92745", "0.42632", "0.26557")),
    2: ((1.0, -2.0, 0.4, 1.0, 2.0, 0.4), ("0.00189", "0.00000", "0.02185", "0.02185")),
    3: ((1.0, 0.0, 1000.0, 1.0, 0.0, 0.01), ("460.894", "19.5975", "0.57506", "5.99924")),
    4: ((1.0, 0.0, 0.01, 1.0, 0.0, 100.0), ("46.0950", "-6.19633", "5.99242", "0.57511")),
    5: ((5.99924, 19.5975, 460.894, 5.99242, -6.19633, 46.0950),
        ("1691.64", "8.68975", "14.2823", "31.0426")),
}


def _last_digit_unit(value_text):
    """One unit in the last printed decimal of a table entry, e.g. '0.30313' -> 1e-5."""
    return 10.0 ** (-len(value_text.split(".")[1]))


# --------------------------------------------------------------------------------------------
# Riemann problem
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_riemann_star_states_match_toro_table_4_3(number):
    states, table = TORO_TESTS[number]
    solution = solve_riemann(*states, GAMMA_TORO)
    computed = (solution.p_star, solution.u_star, solution.rho_star_left,
                solution.rho_star_right)
    for name, value, printed in zip(("p*", "u*", "rho*L", "rho*R"), computed, table):
        # Within half a unit of the last digit Toro prints: it rounds to his value.
        assert abs(value - float(printed)) <= 0.5 * _last_digit_unit(printed), (number, name,
                                                                                 value)


def test_riemann_toro_test_5_matches_to_the_printed_significant_figures():
    # Toro's Test 5 entries (1691.64, 8.68975, 14.2823, 31.0426) are 0.7, 2.4, 0.05 and 0.02
    # units of their last digit from the converged root (1691.647, 8.689774, 14.28235,
    # 31.04260); the root itself is checked by the Rankine-Hugoniot test below, so this test
    # asks for the 6 significant figures printed: relative 5e-6.
    states, table = TORO_TESTS[5]
    solution = solve_riemann(*states, GAMMA_TORO)
    computed = (solution.p_star, solution.u_star, solution.rho_star_left,
                solution.rho_star_right)
    np.testing.assert_allclose(computed, [float(printed) for printed in table], rtol=5e-6,
                               atol=0.0)
    assert (solution.left_wave, solution.right_wave) == ("shock", "shock")


def test_sod_tube_star_state_wave_pattern_and_shock_position():
    sod = solve_riemann(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, GAMMA_TORO)
    # printed to 9 decimals (rounding 5e-10): measured 5.1e-11 and 4.9e-11 off
    assert sod.p_star == pytest.approx(0.303130178, abs=1e-9)
    assert sod.u_star == pytest.approx(0.927452620, abs=1e-9)
    assert (sod.left_wave, sod.right_wave) == ("rarefaction", "shock")
    assert sod.shock_speed_left is None and sod.head_speed_right is None
    # printed to 7 decimals (rounding 5e-8): measured 3.2e-8 off
    assert sod.shock_speed_right == pytest.approx(1.7521557, abs=1e-7)
    assert sod.head_speed_left == pytest.approx(-math.sqrt(1.4), rel=1e-15)
    t, x0 = 0.2, 0.5
    shock = sod.shock_position(t, x0=x0)
    assert shock == pytest.approx(x0 + 0.2 * 1.7521557, abs=2e-8)  # measured 6.4e-9 (0.2 x 3.2e-8)
    np.testing.assert_allclose(sod.shock_position(np.array([0.0, t]), x0=x0), [x0, shock])
    rho, u, p = sod.sample(np.array([shock - 1e-9, shock + 1e-9]), t, x0=x0)
    np.testing.assert_allclose(rho, [sod.rho_star_right, 0.125], rtol=1e-14)
    np.testing.assert_allclose(u, [sod.u_star, 0.0], rtol=1e-14)
    contact = sod.contact_position(t, x0=x0)
    rho, _, _ = sod.sample(np.array([contact - 1e-9, contact + 1e-9]), t, x0=x0)
    np.testing.assert_allclose(rho, [sod.rho_star_left, sod.rho_star_right], rtol=1e-14)
    # far away from the waves: the initial states
    rho, u, p = sod.sample(np.array([-10.0, 10.0]), t, x0=x0)
    np.testing.assert_array_equal(rho, [1.0, 0.125])
    np.testing.assert_array_equal(p, [1.0, 0.1])


def _shock_frame_flux_mismatch(upstream, downstream, shock_speed, gamma):
    """Relative jumps of the mass, momentum and energy fluxes in the frame of a shock."""
    fluxes = []
    for rho, u, p in (upstream, downstream):
        w = u - shock_speed
        enthalpy = gamma / (gamma - 1.0) * p / rho
        fluxes.append(np.array([rho * w, rho * w * w + p, rho * w * (enthalpy + 0.5 * w * w)]))
    scale = np.abs(fluxes[0]) + np.abs(fluxes[1])
    return np.abs(fluxes[0] - fluxes[1]) / scale


@pytest.mark.parametrize("number", [1, 3, 4, 5])
def test_riemann_shocks_satisfy_rankine_hugoniot(number):
    states, _ = TORO_TESTS[number]
    solution = solve_riemann(*states, GAMMA_TORO)
    t = 0.1
    n_shocks = 0
    for shock_speed in (solution.shock_speed_left, solution.shock_speed_right):
        if shock_speed is None:
            continue
        n_shocks += 1
        position = shock_speed * t
        offset = 1e-9 * max(1.0, abs(position))
        rho, u, p = solution.sample(np.array([position - offset, position + offset]), t)
        mismatch = _shock_frame_flux_mismatch((rho[0], u[0], p[0]), (rho[1], u[1], p[1]),
                                              shock_speed, GAMMA_TORO)
        # the states either side of the offset are the constant ones: round-off (measured
        # <= 1.0e-15), so the bound is a round-off floor
        assert np.all(mismatch < 1e-12), (number, mismatch)
    assert n_shocks == {1: 1, 3: 1, 4: 1, 5: 2}[number]


@pytest.mark.parametrize("number, side", [(1, "left"), (2, "left"), (2, "right"),
                                          (3, "left"), (4, "right")])
def test_riemann_rarefaction_fan_is_isentropic_and_self_similar(number, side):
    states, _ = TORO_TESTS[number]
    solution = solve_riemann(*states, GAMMA_TORO)
    gamma = GAMMA_TORO
    head = getattr(solution, f"head_speed_{side}")
    tail = getattr(solution, f"tail_speed_{side}")
    t = 0.25
    speeds = np.linspace(min(head, tail), max(head, tail), 201)[1:-1]
    rho, u, p = solution.sample(speeds * t, t)
    rho_k, p_k = ((solution.rho_left, solution.p_left) if side == "left"
                  else (solution.rho_right, solution.p_right))
    u_k = solution.u_left if side == "left" else solution.u_right
    # isentropic: p / rho^gamma is the undisturbed state's value throughout the fan
    np.testing.assert_allclose(p / rho ** gamma, p_k / rho_k ** gamma, rtol=1e-12)
    # a characteristic fan: x / t = u - a (left) or u + a (right) ...
    sound_speed = np.sqrt(gamma * p / rho)
    sign = -1.0 if side == "left" else 1.0
    np.testing.assert_allclose(u + sign * sound_speed, speeds, rtol=1e-12, atol=1e-12)
    # ... carrying the Riemann invariant of the undisturbed side
    a_k = math.sqrt(gamma * p_k / rho_k)
    np.testing.assert_allclose(u - sign * 2.0 * sound_speed / (gamma - 1.0),
                               u_k - sign * 2.0 * a_k / (gamma - 1.0), rtol=1e-12, atol=1e-12)
    # self-similar: the same state at (x, t) and (3 x, 3 t)
    later = solution.sample(3.0 * speeds * t, 3.0 * t)
    for now_field, later_field in zip((rho, u, p), later):
        np.testing.assert_allclose(later_field, now_field, rtol=1e-13, atol=1e-15)
    # continuous at the head (the undisturbed state) and the tail (the star state)
    edges = solution.sample(np.array([head, tail]) * t, t)
    np.testing.assert_allclose(edges[2], [p_k, solution.p_star], rtol=1e-9)


def test_symmetric_riemann_problems_have_zero_contact_speed():
    collision = solve_riemann(1.0, 1.0, 1.0, 1.0, -1.0, 1.0, GAMMA_TORO)
    assert collision.u_star == 0.0
    assert collision.rho_star_left == collision.rho_star_right
    assert collision.shock_speed_left == -collision.shock_speed_right
    expansion = solve_riemann(*TORO_TESTS[2][0], GAMMA_TORO)
    assert expansion.u_star == 0.0
    assert expansion.head_speed_left == -expansion.head_speed_right
    # mirror image of the Sod tube: same p*, opposite u*
    sod = solve_riemann(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, GAMMA_TORO)
    mirror = solve_riemann(0.125, 0.0, 0.1, 1.0, 0.0, 1.0, GAMMA_TORO)
    assert mirror.p_star == pytest.approx(sod.p_star, rel=1e-14)
    assert mirror.u_star == pytest.approx(-sod.u_star, rel=1e-14)
    x = np.linspace(-0.45, 0.45, 91)
    for field, mirrored in zip(sod.sample(x, 0.2), mirror.sample(-x[::-1], 0.2)):
        np.testing.assert_allclose(np.abs(field), np.abs(mirrored[::-1]), rtol=1e-13)


def test_riemann_errors():
    with pytest.raises(ValueError, match="vacuum"):
        solve_riemann(1.0, -4.0, 0.4, 1.0, 4.0, 0.4, GAMMA_TORO)
    with pytest.raises(ValueError, match="rho_right"):
        solve_riemann(1.0, 0.0, 1.0, 0.0, 0.0, 0.1, GAMMA_TORO)
    with pytest.raises(ValueError, match="gamma"):
        solve_riemann(1.0, 0.0, 1.0, 0.125, 0.0, 0.1, 1.0)
    with pytest.raises(ValueError, match="rarefaction"):
        solve_riemann(*TORO_TESTS[4][0], GAMMA_TORO).shock_position(0.1)
    with pytest.raises(ValueError, match="t must be"):
        solve_riemann(*TORO_TESTS[1][0], GAMMA_TORO).sample(np.zeros(3), 0.0)


# --------------------------------------------------------------------------------------------
# Sedov-Taylor blast
# --------------------------------------------------------------------------------------------

def test_sedov_xi0_matches_the_literature():
    # Kamm & Timmes (2007), spherical, uniform density: alpha = 0.4936 (gamma = 5/3) and
    # 0.8510 (gamma = 1.4), i.e. xi0 = alpha^(-1/5) = 1.1517 and 1.0328 (Taylor 1950: 1.033).
    # printed to 4 decimals (rounding 5e-5): measured -3.4e-5 and -2.3e-5
    assert SedovSolution(5.0 / 3.0).xi0 == pytest.approx(1.1517, abs=1e-4)
    assert SedovSolution(1.4).xi0 == pytest.approx(1.0328, abs=1e-4)
    # Kamm & Timmes' gamma = 1.4 energy constants for the three geometries; their planar one
    # counts one side of the plane (this module's 1D energy counts both, hence the 2).
    alphas = {d: SedovSolution(1.4, dimensions=d).alpha for d in (1, 2, 3)}
    # measured +8.4e-5, +7.5e-5 (within the 4 printed digits) and +4.5e-4
    assert alphas[3] == pytest.approx(0.8510, rel=2.5e-4)
    assert alphas[2] == pytest.approx(0.9840, rel=2.5e-4)
    assert alphas[1] / 2.0 == pytest.approx(0.5385, rel=1e-3)


def _blast_energy(solution, t, n_nodes=400):
    """Kinetic + thermal energy inside the shock by Gauss-Legendre quadrature in r."""
    radius = solution.shock_radius(t)
    nodes, weights = np.polynomial.legendre.leggauss(n_nodes)
    r = 0.5 * radius * (nodes + 1.0)
    rho, v, p = solution.profiles(r, t)
    density = 0.5 * rho * v ** 2 + p / (solution.gamma - 1.0)
    shell = GEOMETRY_FACTOR[solution.dimensions] * r ** (solution.dimensions - 1)
    return 0.5 * radius * float(np.sum(weights * density * shell))


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
@pytest.mark.parametrize("dimensions", [1, 2, 3])
def test_sedov_profiles_hold_the_blast_energy(gamma, dimensions):
    solution = SedovSolution(gamma, energy=2.5, rho0=0.7, dimensions=dimensions)
    for t in (0.05, 1.3):
        # measured agreement 1.0e-13 at worst (400 Gauss-Legendre nodes against the
        # quadrature of xi0)
        assert _blast_energy(solution, t) == pytest.approx(2.5, rel=3e-13)


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_sedov_post_shock_state_is_the_strong_shock_jump(gamma):
    solution = SedovSolution(gamma, energy=1.0, rho0=2.0)
    t = 0.3
    radius = solution.shock_radius(t)
    assert radius == pytest.approx(solution.xi0 * (t ** 2 / 2.0) ** 0.2, rel=1e-15)
    rho, v, p = solution.profiles(np.array([radius, radius * (1.0 + 1e-12)]), t)
    assert rho[0] == pytest.approx(2.0 * (gamma + 1.0) / (gamma - 1.0), rel=1e-12)
    assert (rho[1], v[1], p[1]) == (2.0, 0.0, 0.0)
    mismatch = _shock_frame_flux_mismatch((2.0, 0.0, 1e-300), (rho[0], v[0], p[0]),
                                          solution.shock_speed(t), gamma)
    assert np.all(mismatch < 1e-10)


def test_sedov_profiles_are_self_similar():
    solution = SedovSolution(5.0 / 3.0, energy=1.0, rho0=1.0)
    scaled_radius = np.linspace(0.0, 1.0, 101)
    collapsed = []
    for t in (0.01, 0.7):
        rho2, v2, p2 = solution.post_shock_state(t)
        rho, v, p = solution.profiles(scaled_radius * solution.shock_radius(t), t)
        collapsed.append(np.array([rho / rho2, v / v2, p / p2]))
    np.testing.assert_allclose(collapsed[0], collapsed[1], rtol=1e-10, atol=1e-300)
    # the centre: zero density and velocity, finite pressure (0.3062 p2 for gamma = 5/3)
    assert collapsed[0][0, 0] == 0.0 and collapsed[0][1, 0] == 0.0
    assert 0.30 < collapsed[0][2, 0] < 0.31  # measured 0.3062 (Sedov's 0.306)


@pytest.mark.parametrize("gamma, dimensions", [(5.0 / 3.0, 3), (1.4, 3), (1.4, 2),
                                               (5.0 / 3.0, 1)])
def test_sedov_profiles_solve_the_euler_equations(gamma, dimensions):
    # Central differences of the exact profiles in r and t: the residuals of continuity,
    # momentum and entropy advection, relative to their natural scales, vanish to the
    # O(h^2) ~ 1e-8 truncation error (measured 4e-10 to 5e-8; changing one exponent of the
    # closed form by 0.1 % raises them to >= 5e-5).
    solution = SedovSolution(gamma, dimensions=dimensions)
    t = 1.0
    radius = solution.shock_radius(t)
    r = radius * np.linspace(0.2, 0.95, 16)
    h_r, h_t = 1e-5 * radius, 1e-5 * t

    def fields(r_values, time):
        rho, v, p = solution.profiles(r_values, time)
        return rho, v, p, np.log(p / rho ** gamma)

    rho, v, p, _ = fields(r, t)
    plus_r, minus_r = fields(r + h_r, t), fields(r - h_r, t)
    plus_t, minus_t = fields(r, t + h_t), fields(r, t - h_t)

    def d_dr(k):
        return (plus_r[k] - minus_r[k]) / (2.0 * h_r)

    def d_dt(k):
        return (plus_t[k] - minus_t[k]) / (2.0 * h_t)

    mass_flux_r = ((plus_r[0] * plus_r[1] - minus_r[0] * minus_r[1]) / (2.0 * h_r))
    continuity = d_dt(0) + mass_flux_r + (dimensions - 1) * rho * v / r
    momentum = rho * (d_dt(1) + v * d_dr(1)) + d_dr(2)
    entropy_advection = d_dt(3) + v * d_dr(3)
    rho2, v2, p2 = solution.post_shock_state(t)
    # measured at worst (over the four cases) 5.1e-8, 2.5e-8 and 6.4e-9
    assert np.max(np.abs(continuity)) < 1.5e-7 * rho2 * v2 / radius
    assert np.max(np.abs(momentum)) < 7.5e-8 * p2 / radius
    assert np.max(np.abs(entropy_advection)) < 2e-8 * v2 / radius


def test_sedov_errors():
    with pytest.raises(ValueError, match="gamma"):
        SedovSolution(2.0)
    with pytest.raises(ValueError, match="dimensions"):
        SedovSolution(1.4, dimensions=4)
    with pytest.raises(ValueError, match="t must be"):
        SedovSolution(1.4).profiles(np.ones(2), 0.0)


# --------------------------------------------------------------------------------------------
# Noh implosion
# --------------------------------------------------------------------------------------------

def test_noh_post_shock_density_and_shock_radius():
    assert noh_post_shock_density(5.0 / 3.0, 1.0, 3) == pytest.approx(64.0, rel=1e-14)
    assert noh_post_shock_density(5.0 / 3.0, 1.0, 2) == pytest.approx(16.0, rel=1e-14)
    assert noh_post_shock_density(5.0 / 3.0, 1.0, 1) == pytest.approx(4.0, rel=1e-14)
    assert noh_post_shock_density(1.4, 2.0, 3) == pytest.approx(2.0 * 6.0 ** 3, rel=1e-14)
    assert noh_shock_radius(0.6, 5.0 / 3.0, 1.0) == pytest.approx(0.2, rel=1e-14)
    assert noh_shock_radius(0.6, 1.4, 2.0) == pytest.approx(0.24, rel=1e-14)
    rho, v, p = noh_solution(np.array([0.0, 0.1999, 0.2001, 1.0]), 0.6)
    np.testing.assert_allclose(rho[:2], 64.0, rtol=1e-14)
    np.testing.assert_allclose(p[:2], 64.0 / 3.0, rtol=1e-14)
    np.testing.assert_array_equal(v, [0.0, 0.0, -1.0, -1.0])
    assert rho[3] == pytest.approx(1.6 ** 2, rel=1e-14)
    # t = 0: the initial state everywhere
    rho, v, p = noh_solution(np.array([0.0, 0.5]), 0.0)
    np.testing.assert_array_equal(rho, [1.0, 1.0])
    np.testing.assert_array_equal(v, [-1.0, -1.0])


def _noh_integral(integrand, radius, shock_radius, dimensions, n_nodes=64):
    """s_d int_0^radius integrand(r) r^(d-1) dr, Gauss-Legendre on each side of the shock."""
    nodes, weights = np.polynomial.legendre.leggauss(n_nodes)
    total = 0.0
    for low, high in ((0.0, shock_radius), (shock_radius, radius)):
        r = low + 0.5 * (high - low) * (nodes + 1.0)
        total += 0.5 * (high - low) * float(np.sum(weights * integrand(r) * r ** (dimensions
                                                                                - 1)))
    return GEOMETRY_FACTOR[dimensions] * total


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
@pytest.mark.parametrize("dimensions", [1, 2, 3])
def test_noh_mass_and_energy_budget(gamma, dimensions):
    # All the gas inside R at time t started inside R + v0 t; every gram of it has specific
    # energy v0^2 / 2 (kinetic ahead of the shock, thermal behind it).
    rho0, v0, t, radius = 1.3, 0.8, 0.9, 1.0
    shock_radius = noh_shock_radius(t, gamma, v0)

    def density(r):
        return noh_solution(r, t, gamma, rho0, v0, dimensions)[0]

    def energy_density(r):
        rho, v, p = noh_solution(r, t, gamma, rho0, v0, dimensions)
        return 0.5 * rho * v ** 2 + p / (gamma - 1.0)

    initial_mass = GEOMETRY_FACTOR[dimensions] * rho0 * (radius + v0 * t) ** dimensions \
        / dimensions
    mass = _noh_integral(density, radius, shock_radius, dimensions)
    assert mass == pytest.approx(initial_mass, rel=1e-12)
    energy = _noh_integral(energy_density, radius, shock_radius, dimensions)
    assert energy == pytest.approx(0.5 * v0 ** 2 * initial_mass, rel=1e-12)


@pytest.mark.parametrize("dimensions", [1, 2, 3])
def test_noh_shock_satisfies_rankine_hugoniot(dimensions):
    gamma, t = 5.0 / 3.0, 0.6
    shock_radius = noh_shock_radius(t, gamma, 1.0)
    rho, v, p = noh_solution(np.array([shock_radius, shock_radius * (1.0 + 1e-13)]), t,
                             gamma, dimensions=dimensions)
    mismatch = _shock_frame_flux_mismatch((rho[1], v[1], 1e-300), (rho[0], v[0], p[0]),
                                          0.5 * (gamma - 1.0) * 1.0, gamma)
    # the inflow sampled 1e-13 outside the shock differs by ~1e-13 (measured <= 7.5e-14)
    assert np.all(mismatch < 2.5e-13), mismatch


def test_noh_errors():
    with pytest.raises(ValueError, match="t must be"):
        noh_solution(np.ones(2), -1.0)
    with pytest.raises(ValueError, match="dimensions"):
        noh_solution(np.ones(2), 1.0, dimensions=4)
    with pytest.raises(ValueError, match="r must be"):
        noh_solution(np.array([-1.0]), 1.0)


# --- Kelvin-Helmholtz linear theory (galsph.references.kh_linear) -------------------------

def test_spectral_derivative_is_exact_on_fourier_modes():
    from galsph.references.kh_linear import periodic_derivative_matrix

    y = np.arange(32) / 32
    d = periodic_derivative_matrix(32)
    np.testing.assert_allclose(d @ np.sin(6 * np.pi * y), 6 * np.pi * np.cos(6 * np.pi * y),
                               atol=1e-11)
    with pytest.raises(ValueError, match="even"):
        periodic_derivative_matrix(31)


def test_kh_linear_growth_rate_of_the_mcnally_profile_converges():
    """The scene's reference rate (kelvin_helmholtz.LINEAR_GROWTH_RATE, solved at N = 512)
    against the solve at N = 256: measured 2.8317 against 2.8319 (7e-5)."""
    from galsph.references.kh_linear import growth_rate
    from galsph.scenes import kelvin_helmholtz as kh

    rate = growth_rate(kh.density, kh.shear_velocity, kh.PRESSURE, kh.GAMMA, 4 * np.pi, n=256)
    assert rate == pytest.approx(kh.LINEAR_GROWTH_RATE, rel=3e-4)


def test_kh_linear_growth_rate_of_the_tanh_shear_layer_is_michalkes():
    """The incompressible (P = 1e4: Mach 0.008), uniform-density tanh layer U = U0 tanh(y /
    delta) has its fastest mode at k delta = 0.4446 growing at 0.1897 U0 / delta (Michalke
    1964; Drazin & Reid 2004, §31). Two such layers 25 delta apart in the periodic interval,
    delta = 0.02: measured 1.8e-5 off at N = 256."""
    from galsph.references.kh_linear import growth_rate

    delta = 0.02

    def shear(y):
        return np.tanh((y - 0.25) / delta) - np.tanh((y - 0.75) / delta) - 1.0

    rate = growth_rate(np.ones_like, shear, 1e4, 5.0 / 3.0, 0.4446 / delta, n=256)
    assert rate == pytest.approx(0.1897 / delta, rel=1e-4)


def test_kh_linear_mode_amplitude_of_the_seed():
    """The seeded flow's M(t) in linear theory: M(0) is the seed, the same at N = 128 and
    256 (measured 2.2e-3 relative at most), and once the seed's decaying modes have gone it
    grows at the fastest eigenvalue: ln(M(1.5) / M(1)) / 0.5 = 2.8285 against sigma =
    2.8319."""
    from galsph.scenes import kelvin_helmholtz as kh

    times = np.arange(16) * 0.1
    amplitude = kh.linear_amplitude(times)
    assert amplitude[0] == pytest.approx(kh.SEED, rel=1e-12)
    assert amplitude[3] < amplitude[0]  # the transient dip (0.0083 at t = 0.3)
    late = np.log(amplitude[15] / amplitude[10]) / 0.5
    assert late == pytest.approx(kh.LINEAR_GROWTH_RATE, rel=4e-3)  # measured 1.2e-3
    from galsph.references.kh_linear import linear_mode_amplitude
    coarse = linear_mode_amplitude(kh.density, kh.shear_velocity, kh.PRESSURE, kh.GAMMA,
                                   4 * np.pi, kh.SEED, kh.mode_weight, times, n=128)
    np.testing.assert_allclose(coarse, amplitude, rtol=6e-3)
    with pytest.raises(ValueError, match="increase from 0"):
        linear_mode_amplitude(kh.density, kh.shear_velocity, kh.PRESSURE, kh.GAMMA,
                              4 * np.pi, kh.SEED, kh.mode_weight, [0.1, 0.2])
