"""Non-convex planning by sequential convex programming: keep-outs and swarms.

``keepout`` (linearised keep-out half-spaces and exact continuous-time
clearances), ``stack`` (the SOCPs of several vehicles side by side),
``scp`` (the SCP loop with its trust region and merit), ``result`` (what it
returns) and ``swarm`` (joint planning of a `Swarm`).
"""
