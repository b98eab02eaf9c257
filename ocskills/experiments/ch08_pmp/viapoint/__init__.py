"""``ch8-viapoint``: PMPs vs DMPs on the one-dimensional via-point task (ch. 8.3.1)."""
