"""The Section IV navigation planner: paths, obstacles, the footstep map (eqs. 25-26), barriers,
the path CLF, solvers, fallbacks."""
