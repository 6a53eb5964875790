"""mixteam planner."""
