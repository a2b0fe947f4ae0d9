"""Where a replanned path starts, so the commanded setpoint does not jump.

The commanded specific force is ``U = u_ff + Kp e + Kd e' + Ki int(e)``
with ``e = reference - estimate`` (`offboard.guidance.tracking`). At a switch the
new plan's start state becomes the reference. The choices:

- **From the estimate** (``blend = 1``): the errors vanish in one tick, so
  ``U`` steps by ``Kp e + Kd e'`` (0.6 m/s^2 at 10 cm with Kp = 6), at 20
  switches a second.
- **From the old reference** (``blend = 0``): no step, but the plan never
  moves toward the vehicle; recovery is left to the tracker alone.
- **First thrust fixed to the last command** (the full command, feedback
  included): an equality the planner would have to meet exactly, often
  outside the planning margins; it is kept as the weaker, rate-limit form
  below.
- **Blend** (chosen): start from ``ref + blend (est - ref)``. ``U`` steps
  by ``blend (Kp e + Kd e')`` at a switch, and the plan reaches the
  vehicle geometrically, ``(1 - blend)^k`` after k switches (0.75^8 = 0.1
  in 0.4 s at 20 Hz with the default 0.25). The feed-forward part of the
  step, ``u_new(lead) - u_old(ts + lead)``, is small because the new plan
  solves nearly the old plan's tail problem (principle of optimality);
  `tests/replanning/test_replanning.py` measures both parts.

The feed-forward itself is held continuous by the planner where the
mission has a thrust-rate limit (``jerk_max``): the new plan's first u is
within one step's change of the u flown before the switch
(`offboard.mission.model.Mission.start_accel`), as between any two nodes of one
plan. The integral term is untouched by a switch.
"""

from __future__ import annotations

import numpy as np

DEFAULT_BLEND = 0.25
"""Share of the reference-to-estimate gap a switch closes."""


def splice_start(
    ref_position_world: np.ndarray,
    ref_velocity_world: np.ndarray,
    est_position_world: np.ndarray,
    est_velocity_world: np.ndarray,
    blend: float = DEFAULT_BLEND,
) -> tuple[np.ndarray, np.ndarray]:
    """The start (position m, velocity m/s) of a replanned path at the switch time.

    Args:
        ref_position_world: the flown reference at the switch time, m.
        ref_velocity_world: its velocity, m/s.
        est_position_world: the estimate predicted to the switch time, m.
        est_velocity_world: its velocity, m/s.
        blend: 0 keeps the reference, 1 takes the estimate.

    Raises:
        ValueError: ``blend`` outside [0, 1].
    """
    if not 0.0 <= blend <= 1.0:
        raise ValueError(f"blend = {blend}: expected 0 <= blend <= 1")
    ref_p = np.asarray(ref_position_world, float)
    ref_v = np.asarray(ref_velocity_world, float)
    p = ref_p + blend * (np.asarray(est_position_world, float) - ref_p)
    v = ref_v + blend * (np.asarray(est_velocity_world, float) - ref_v)
    return p, v
