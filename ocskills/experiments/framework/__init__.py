"""The experiment framework: registry, budgets, overrides, runner, executors, results, figures."""
