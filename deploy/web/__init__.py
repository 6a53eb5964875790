"""Pages a person uses while a team runs: the tablet gateway and the experimenter's live view."""
