"""``ocskills demo``: the library's main job in one run."""
