"""The robots, declared ManiSkill3-style from primitives: the Fetch (kitting) and a PR2-like fetcher (fetch/build)."""
