"""The pilot team's planner (004): allocation and schedule of two Lego kits of seven steps with the Tercio-class
engine, dispatch, and the replan after the fetcher Kooka fails (autonomous, or the participant's choice)."""
