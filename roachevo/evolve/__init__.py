"""The generation loop (Algorithm 2 of the report) and its events; no file or console I/O."""
