"""Regression shared by value functions and model learning: locally weighted regression (LWR)."""
