"""Iterative LQG with box control limits: driver, backward pass, recursion, forward pass."""
