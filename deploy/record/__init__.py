"""A session's record: the recorder peer, replay, the audit of a run, the members' lag."""
