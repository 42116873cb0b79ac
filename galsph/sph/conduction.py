"""SPHENIX's artificial-conduction switch: each particle's alpha_D, raised at jumps of u.

Purpose
-------
``SPH: conduction: sphenix`` (Borrow et al. 2022; SWIFT's SPHENIX scheme) gives every gas
particle its own conduction coefficient alpha_D (``DiffusionAlpha``), used in the pair form of
:mod:`galsph.sph.forces`. It grows where u has curvature (a contact discontinuity, a mixing
layer) and decays on a kernel crossing elsewhere::

    d alpha_D,i / dt = beta_D H_i lap u_i / sqrt(u_i) - (alpha_D,i - alpha_D,min) v_sig,i / H_i,

(H the kernel support, v_sig,i the largest signal velocity over the neighbours, lap u the
Brookshaw estimate of the force pass), integrated with the particle's step, then clipped::

    alpha_D,min <= alpha_D,i <= alpha_D,max (1 - max_j alpha_V,j / alpha_V,max),

the upper bound being SPHENIX's shock limiter: where the viscosity switch has raised alpha_V
(a shock), conduction is switched off, so a shock's entropy jump is not diffused away. That
limiter needs a viscosity alpha that follows shocks, so this switch requires ``SPH:
viscosity_switch: cullen_dehnen``.

Departure from SWIFT: SWIFT computes lap u in a gradient loop of the same step, before the
forces. galsph has no third neighbour loop; the force pass computes lap u, the neighbour
maximum of alpha_V and v_sig, and the next pass of the particle uses them: a forward-Euler step
of the equation above from the time of that force pass (one particle step late; SWIFT's rate is
evaluated at the start of the step it is applied over as well, so both are first order).

Parameters read (passed in by the caller)
-----------------------------------------
``SPH: diffusion_alpha`` (the starting alpha_D; SWIFT's default 0), ``diffusion_beta`` (1),
``diffusion_alpha_min`` (0), ``diffusion_alpha_max`` (1), ``viscosity_alpha_max``. The names
and defaults are SWIFT's (``src/hydro/SPHENIX/hydro_parameters.h``).

References
----------
Borrow, Schaller, Bower & Schaye (2022), MNRAS 511, 2367 (SPHENIX); Price (2008), J. Comp.
Phys. 227, 10040; Schaller et al. (2015) and Schaye et al. (2015, appendix) for the source and
decay terms.
"""

from __future__ import annotations

import numpy as np


def update_diffusion_alpha(alpha_d, active, laplacian, energy, support, signal_velocity,
                           neighbour_viscosity_max, dt, beta, alpha_min, alpha_max,
                           viscosity_alpha_max):
    """Advance alpha_D of the ``active`` gas over ``dt`` (module docstring), in place.

    Parameters
    ----------
    alpha_d : (n_gas,) ndarray
        Every gas particle's alpha_D; the active entries are updated.
    active : (M,) array of int
        Gas indices to update.
    laplacian, energy, support, signal_velocity, neighbour_viscosity_max : (n_gas,) ndarray
        lap u (from the particle's last force pass), u, the kernel support H, v_sig and the
        largest neighbour alpha_V, of all gas.
    dt : (M,) ndarray
        Time since the force pass that gave ``laplacian`` (0 on the first pass: no change
        but the clipping).
    beta, alpha_min, alpha_max, viscosity_alpha_max : float
        ``SPH: diffusion_beta, diffusion_alpha_min, diffusion_alpha_max,
        viscosity_alpha_max``.
    """
    h = support[active]
    alpha = alpha_d[active]
    with np.errstate(divide="ignore", invalid="ignore"):
        source = beta * h * laplacian[active] / np.sqrt(energy[active])
        decay = (alpha - alpha_min) * signal_velocity[active] / h
    rate = np.where(np.isfinite(source), source, 0.0) - np.where(np.isfinite(decay), decay, 0.0)
    alpha = np.maximum(alpha + rate * dt, alpha_min)
    limit = alpha_max * (1.0 - neighbour_viscosity_max[active] / viscosity_alpha_max)
    alpha_d[active] = np.minimum(alpha, np.maximum(limit, alpha_min))
