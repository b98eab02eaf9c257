"""``ch8-balance4``: PMP vs DMP on the 4-link push balancing (ch. 8.3.2)."""
