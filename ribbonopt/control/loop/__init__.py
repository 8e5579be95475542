"""The sampled loop: the controller's structure, the closed loop, its transfer functions, the damping of every mode and its gradient."""
