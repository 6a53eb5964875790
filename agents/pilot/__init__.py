"""The pilot team's members (004 IV.A): the youBots Kooka and Burra, and the human builder (a simulated participant)."""
