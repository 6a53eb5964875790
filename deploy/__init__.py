"""mixteam deploy."""
