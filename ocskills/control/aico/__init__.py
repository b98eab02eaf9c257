"""Approximate Inference Control (AICO) with torque and joint limits (ch. 8 appendix)."""
