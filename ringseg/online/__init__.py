"""Online identification: Algorithm 1 and the prototypes over a stream (see stream.py, identifier.py)."""
