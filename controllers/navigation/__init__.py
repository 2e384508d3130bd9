"""The Section IV navigation planner: paths, obstacles, the footstep map (eqs. 25-26), the foot
and the walker's step limits it is given, inflation, barriers, the path CLF, solvers, fallbacks."""
