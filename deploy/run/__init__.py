"""Running a team: the launcher, one peer's process, the e-stop command, orphaned peers."""
