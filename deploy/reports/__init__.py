"""Reports of one run: the data read from a record, its figures and its HTML page."""
