"""The pilot study's lab of 004 (section IV.A): two Lego kits of seven steps, part bins on a shelf away from the
build benches, a human builder and two youBots (Burra builds, Kooka fetches), in SAPIEN physics."""
