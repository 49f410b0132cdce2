"""The rotating-unit mechanism: the kinematics of the deployed patch and its Poisson's ratio."""
