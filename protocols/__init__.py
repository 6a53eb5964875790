"""mixteam protocols."""
