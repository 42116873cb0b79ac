"""Time-step criteria (DESIGN §2.4). Each returns the wanted step of the active particles.

Parameters read: ``TimeIntegration: eta`` (gravity accuracy), ``max_dt_RMS_factor`` (the
comoving displacement limit).
"""

from __future__ import annotations

import numpy as np


def gravity_timestep(accelerations, softening, eta):
    """dt = sqrt(2 eta eps / |a|), eps the Plummer-equivalent softening (Springel 2005 eq. 34).

    Particles with zero acceleration get an infinite step (the caller caps it at ``dt_max``).
    """
    a = np.sqrt(np.einsum("ij,ij->i", accelerations, accelerations))
    with np.errstate(divide="ignore"):
        return np.sqrt(2.0 * eta * softening / a)


def displacement_timestep(momenta, masses, n_gas, volume, a, hubble, factor, mesh_scale=np.inf):
    """The global step of ln a that limits the rms comoving displacement of each particle type
    (gas, dark matter) to ``factor`` times the smaller of its mean spacing and the mesh scale
    r_s (GADGET-2 ``find_dt_displacement_constraint``, SWIFT ``max_dt_RMS_factor``)::

        dln a = factor H a^2 min(r_s, d) / sqrt(<|p|^2>),   d = (m_min V / M)^(1/3),

    p = a^2 dx'/dt (so p / a^2 is dx'/dt and H dt = dln a), d the mean comoving spacing of
    the type's lightest particles in the box of volume V. inf when nothing moves.
    """
    step = np.inf
    for part in (slice(0, n_gas), slice(n_gas, len(masses))):
        m = masses[part]
        if m.size == 0:
            continue
        v2 = float(np.mean(np.einsum("ij,ij->i", momenta[part], momenta[part])))
        if not v2 > 0:
            continue
        spacing = np.cbrt(float(m.min()) * volume / float(m.sum()))
        step = min(step, factor * hubble * a * a * min(mesh_scale, spacing) / np.sqrt(v2))
    return step
