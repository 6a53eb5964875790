"""mixteam world."""
