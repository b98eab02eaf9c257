"""Muscle synergies: synchronous (ch. 5.1), time-varying (ch. 5.2.4), the synergy primitive."""
