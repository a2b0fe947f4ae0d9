"""The vehicle model the planner and the estimator share: a point mass under gravity.

World frame (x East, y North, z up), state ``x = (r, v)`` in m and m/s, input
the commanded specific force ``u`` (m/s^2), acceleration ``a = u + g``. Over
a step of ``dt`` seconds with ``u`` held (zero-order hold) the exact
discretisation is ``x_k+1 = A x_k + B (u_k + g)`` (thesis eq. 3.2 prints
``B`` without the second ``dt``; that is a typo).
"""

from __future__ import annotations

import numpy as np


def zoh_matrices(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH of the double integrator: ``x_k+1 = A x_k + B (u_k + g)``.

    ``A = [I dt I; 0 I]``, ``B = [dt^2/2 I; dt I]`` for ``x = (r, v)``, dt in s.
    The planner's formulation uses the equivalent second differences; this
    form is for the estimator, simulation and checking against ``expm``.
    """
    eye = np.eye(3)
    A = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
    B = np.vstack([0.5 * dt * dt * eye, dt * eye])
    return A, B
