"""The kitting team's simulated members (000): the participant and the Fetch."""
