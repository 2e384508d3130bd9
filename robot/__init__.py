"""A 21-DOF MuJoCo biped, its gait, stride-to-stride controller and footstep map."""
