"""Execution of policies on the model and in the MuJoCo twin: predicted, model and MuJoCo costs."""
