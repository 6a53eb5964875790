"""A team as the files describe it: team files, their resolution into peer specs, the peer kinds, keys and access control."""
