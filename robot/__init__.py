"""A 21-DOF MuJoCo biped, its gait and stride-to-stride controller; it identifies the planner's
footstep map (:mod:`controllers.navigation.footstep_map`)."""
