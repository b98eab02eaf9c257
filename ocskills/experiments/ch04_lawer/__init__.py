"""Chapter 4 reproductions: LAWER and the CE-based FQI baselines (pendulum swing-up, ...)."""
