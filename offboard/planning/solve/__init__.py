"""How a cone program is solved fast, and safely, again and again.

The path a solve takes (`offboard.planning.convex._solve`), in order:

1. `parametric`: one kept structure per mission shape; a new mission of
   that shape only writes its data into it (and into the solvers kept
   with it);
2. `screening`: the room, corridor and tilt rows far from active are left
   out and checked on the answer (a miss solves every row);
3. `condensing`: the positions inside blocks of nodes are eliminated
   through the dynamics rows that fix them, when that makes the program
   smaller (Clarabel only);
4. `trouble`: a solver that stops without an answer is retried once on
   rescaled data, then the failure names the mission's conditioning.

Each step returns the solution of the program it was given, so the
planner above sees the optimum (or the infeasibility certificate) of the
full program whichever steps ran.
"""
