"""What a mission may ask for: size limits and physical ranges (docs/missions.md).

Every limit is checked before anything is built from the value it bounds:
the file's size and nesting while it is read (`protocol.config_file`), the
number of tables of each array on the parsed file (`offboard.mission.file`),
the final time where it comes in (the file, ``offboard plan --tf``:
`model.check_tf_limit`; a minimum-time search may try longer ones), and
the rest in `Mission` validation (`model.check_limits`), before the
planner allocates a program. A value outside is bad input
(`MissionError`, exit 2) naming the key, the value and the limit, and
pointing to `WHY`.

How the numbers were chosen (measured on the project's 2-core machine;
docs/missions.md has the table):

- ``MAX_STEPS``: Table 4.2 at N = 5000 plans in 0.8 s (146 MB) with Clarabel
  converged (28 iterations); at N = 10 000 it stops at the iteration limit
  (4.2 s, inaccurate) and at 100 000 it takes 22 s. The thesis flies N =
  40-80 and a replan at most 4 x a few hundred.
- ``MAX_TABLES``: what the 1 MiB file limit holds (9 281 corridors; read in
  0.7 s); identical ones are merged (`offboard.planning.duplicates`), so
  only ``MAX_DISTINCT`` different waypoints and corridors each may remain:
  each is one more solve when an infeasible mission is diagnosed, and 100
  full-window corridors at N = 50 solve in 0.18 s (300 take 1.8 s).
- ``MAX_OBSTACLES``: 100 keep-out boxes at N = 40 plan by SCP in 0.9 s.
- ``MAX_VEHICLES``: the decomposed swarm planner (one subproblem per
  vehicle, ``docs/swarms.md``) plans a crossing swap of 16 in about 1 s,
  of 49 in about 5 s and of 64 in about 6 s; the older stacked method
  takes a minute at 16 (choose it for small swarms only).
- Physical ranges: beyond them the program's data spans so many decades
  that Clarabel fails (a thrust-to-weight ratio of 1e12 is reported dual
  infeasible, a 1e300 s flight overflows dt^2), and no quadrotor flies
  there.
"""

from __future__ import annotations

WHY = "(docs/missions.md, Limits)"
"""Where the limits are explained, for the messages."""
MAX_FILE_BYTES = 1 << 20
"""A mission or swarm file is at most 1 MiB."""
MAX_NESTING = 16
"""Arrays, tables and dotted keys nest at most 16 levels deep (a swarm file
needs 5)."""
MAX_STEPS = 5000
"""``[time].steps``: at most 5000 zero-order-hold intervals."""
MAX_TABLES = 10_000
"""``[[waypoints]]``, ``[[corridors]]``: at most this many tables in a file."""
MAX_DISTINCT = 100
"""At most 100 different waypoints and 100 different corridors (identical
tables count once)."""
MAX_OBSTACLES = 100
"""``[[obstacles]]``: at most 100 keep-out shapes."""
MAX_VEHICLES = 64
"""``[[vehicles]]`` of a swarm file: at most 64."""
MAX_COORDINATE_M = 1e6
"""Positions, bounds and obstacles: ``|x| <= 1000 km`` in each component."""
MAX_SPEED_M_S = 1e3
"""Start and final velocities: ``|v| <= 1000 m/s`` in each component."""
MAX_TF_S = 1e5
"""``[time].tf`` and ``reference_tf``: at most 1e5 s (28 h)."""
MAX_THRUST_TO_WEIGHT = 1e3
"""``thrust_max / (mass |g|)`` at most 1000 (quadrotors reach 2-20)."""
MAX_JERK_M_S3 = 1e6
"""``[vehicle].jerk_max`` at most 1e6 m/s^3 (or absent: unlimited)."""
