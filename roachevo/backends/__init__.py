"""Where evaluations run: in this process, in a local process pool, or on a Ray cluster."""
