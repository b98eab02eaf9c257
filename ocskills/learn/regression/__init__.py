"""Regression shared by value functions and model learning: LWR, extra-trees, MLP, tables.

``Regressor`` / ``Predictor`` (``base``) are the interface; ``LwrRegression`` (the LWR of
``lwr``, ch. 8.2.3 and 4.4), ``ExtraTreesRegression``, ``MlpRegression`` and
``TabularRegressor`` implement it.
"""

from ocskills.learn.regression.base import Predictor, Regressor
from ocskills.learn.regression.extra_trees import ExtraTreesRegression, SklearnPredictor
from ocskills.learn.regression.lwr_regression import LwrFunction, LwrRegression
from ocskills.learn.regression.mlp import MlpRegression
from ocskills.learn.regression.tabular import TablePredictor, TabularRegressor

__all__ = [
    "ExtraTreesRegression",
    "LwrFunction",
    "LwrRegression",
    "MlpRegression",
    "Predictor",
    "Regressor",
    "SklearnPredictor",
    "TablePredictor",
    "TabularRegressor",
]
