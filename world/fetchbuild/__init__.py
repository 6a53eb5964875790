"""The fetch/build lab of 001 and 003: its layout, the PR2's and the humans' skills in SAPIEN physics, the world peer."""
