"""The kitting lab of 000: its layout, the Fetch's and the participant's skills in SAPIEN physics, the world peer."""
