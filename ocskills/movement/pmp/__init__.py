"""Planning Movement Primitives (ch. 8.2): via-point cost, parameters, primitive, evaluation."""
