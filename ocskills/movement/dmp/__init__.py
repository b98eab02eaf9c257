"""Dynamic Movement Primitives (ch. 5.2.1, ch. 8 appendix): basis, imitation, policy."""
