"""Chapter 8: Planning Movement Primitives (via-point task, 4-link push balancing)."""
