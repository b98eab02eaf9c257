"""Chapter 3 reproductions: RL with local controllers on adaptive state graphs."""
