"""mixteam agents."""
