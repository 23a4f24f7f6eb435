"""The model: the four-bar legs, the MJCF of the robot, the traced run parameters, the water
wrench, the crank controller and the roll pendulum. Pure functions of numbers; no execution."""
