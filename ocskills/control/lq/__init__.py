"""Linear-quadratic control: LQR (python-control) and the finite-horizon Riccati recursion."""
