"""Flying a swarm: one runner process per vehicle, started together, watched together.

``runner`` (`SwarmFlight`: the joint plan, the runners and their
supervisor), ``start_gate`` (the common mission start across processes),
``separation`` (the closest approach flown, on a common clock),
``summary`` (`SwarmSummary`) and ``figure`` (the plan-view figure).
"""
