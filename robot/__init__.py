"""A 21-DOF MuJoCo biped, its gait and stride-to-stride controller; it identifies the planner's
footstep map (:mod:`controllers.navigation.footstep_map`) and publishes, without MuJoCo, its
foot (:func:`robot.mjcf.foot_geometry`) and step limits (``robot.gait_config.GaitConfig.limits``).
"""
