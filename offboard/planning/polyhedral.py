"""The mission as a QP: polyhedral inner thrust set, minimum energy.

The relaxed thrust set {rho1 <= ||u||, ||u|| <= rho2, u_z >= ||u|| cos theta}
is replaced by a polytope inside it, so every QP plan satisfies the true
conic constraints:

- ``u_z >= rho1`` implies ``||u|| >= rho1``;
- pointing: with M azimuth normals n_i, ``n_i . u_xy <= u_z tan(theta)
  cos(pi/M)`` is the M-gon inscribed in the cone's circle at height u_z;
- thrust: in the meridian plane (s = ||u_xy||, u_z), L chords of the arc
  of radius rho2 from the +z axis to the cone edge bound the cap from
  inside; ``||u_xy|| <= max_i (n_i . u_xy) / cos(pi/M)`` turns each chord
  into M half-spaces that imply it;
- thrust rate (a finite ``jerk_max``): the cube of half-side ``jerk_max dt /
  sqrt(3)`` on each step's change lies inside the rate ball.

Objective: ``dt * sum ||u_k||^2`` (minimum energy), so the program has a
quadratic cost and only linear constraints (a QP).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from offboard.mission.model import Mission
from offboard.planning.formulation import Layout, path_blocks, thrust_rate_steps
from offboard.planning.program import Block, Cone, ConeProgram, assemble, block, term


def thrust_facets(
    rho2: float, theta: float, azimuth: int, elevation: int
) -> tuple[np.ndarray, np.ndarray]:
    """Half-spaces ``G u <= h`` inside the pointing cone and the rho2 ball.

    Returns G (F, 3) and h (F,), with ``F = azimuth * (1 + elevation)``.
    """
    az = 2 * math.pi * np.arange(azimuth) / azimuth
    n_xy = np.column_stack([np.cos(az), np.sin(az)])
    c_m = math.cos(math.pi / azimuth)
    pointing = np.column_stack([n_xy, np.full(azimuth, -math.tan(theta) * c_m)])
    phi = np.linspace(0.0, theta, elevation + 1)
    mid, half = (phi[1:] + phi[:-1]) / 2, (phi[1] - phi[0]) / 2
    chords = np.concatenate(
        [np.column_stack([n_xy * math.sin(p) / c_m, np.full(azimuth, math.cos(p))])
         for p in mid]
    )  # fmt: skip
    G = np.vstack([pointing, chords])
    h = np.concatenate([np.zeros(azimuth), np.full(len(chords), rho2 * math.cos(half))])
    return G, h


def polyhedral_thrust_blocks(
    m: Mission, lay: Layout, azimuth: int, elevation: int
) -> list[Block]:
    """``u_z >= rho1`` and the thrust facets at every step."""
    n = m.steps
    k = np.arange(n)
    G, h = thrust_facets(m.vehicle.rho2, m.vehicle.tilt_max, azimuth, elevation)
    f = len(h)
    rows = np.arange(n * f).reshape(n, f)
    terms = [
        (rows.ravel(), np.repeat(lay.u0 + 3 * k + axis, f), np.tile(G[:, axis], n))
        for axis in range(3)
    ]
    return [
        block("thrust_min_inner", Cone.NONNEG, [term(k, lay.u0 + 3 * k + 2, -1.0)],
              np.full(n, -m.vehicle.rho1), k, "thrust_min"),
        block("thrust_facets", Cone.NONNEG, terms, np.tile(h, n), np.repeat(k, f),
              "thrust_max"),
    ]  # fmt: skip


def thrust_rate_box_block(m: Mission, lay: Layout) -> Block:
    """``|step_p|_i <= jerk_max dt / sqrt(3)`` per axis: inside the rate ball.

    The steps are those of `formulation.thrust_rate_steps`.
    """
    d = thrust_rate_steps(m)
    c = m.vehicle.jerk_max * m.dt / math.sqrt(3)
    r = np.concatenate([d.rows, d.rows + len(d.offset)])
    cols = lay.u0 + np.concatenate([d.cols, d.cols])
    vals = np.concatenate([d.vals, -d.vals])
    b = np.concatenate([c - d.offset, c + d.offset])
    return block("thrust_rate_box", Cone.NONNEG, [(r, cols, vals)], b,
                 np.tile(np.repeat(d.node, 3), 2), "thrust_rate")  # fmt: skip


def build_qp_program(
    m: Mission, azimuth: int = 8, elevation: int = 4, exclude: tuple[str, ...] = ()
) -> ConeProgram:
    """The minimum-energy QP of ``m`` over ``z = [r, u]``."""
    if azimuth < 3 or elevation < 1:
        raise ValueError(
            f"facets: azimuth = {azimuth}, elevation = {elevation}: "
            "expected azimuth >= 3 and elevation >= 1"
        )
    lay = Layout(m.steps, with_sigma=False)
    blocks = path_blocks(m, lay) + polyhedral_thrust_blocks(m, lay, azimuth, elevation)
    if math.isfinite(m.vehicle.jerk_max):
        blocks.append(thrust_rate_box_block(m, lay))
    blocks = [b for b in blocks if b.group not in exclude]
    diag = np.zeros(lay.n)
    diag[lay.u0 :] = 2 * m.dt  # 1/2 z'Pz = dt sum ||u||^2
    return assemble(blocks, np.zeros(lay.n), sp.diags(diag, format="csc"))
