"""Validation experiments: model cross-check and planner validation against Riccati and MuJoCo."""
