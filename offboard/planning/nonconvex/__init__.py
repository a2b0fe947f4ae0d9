"""Non-convex planning by sequential convex programming: keep-outs and swarms.

``keepout`` (linearised keep-out half-spaces and exact continuous-time
clearances), ``stack`` (the SOCPs of several vehicles side by side),
``scp`` (the SCP loop with its trust region and merit), ``result`` (what it
returns) and ``swarm`` (joint planning of a `Swarm`). The decomposed swarm
SCP: ``decomposed`` (the loop), ``vehicle_program`` (one vehicle's
subproblem), ``shares`` (its rows), ``swarm_merit`` (merit, exact
separation check), ``swarm_guess`` (initial guess) and ``executors``
(where the subproblems run).
"""
