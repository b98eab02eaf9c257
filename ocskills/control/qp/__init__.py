"""Small quadratic programmes: box-constrained QP by projected Newton and its KKT refinement."""
