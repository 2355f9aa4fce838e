"""Scene calibration: each arm's ``board_from_rcm`` from jaw-tip touches of known scene points."""
