"""The browser replay viewer: one self-contained meshcat HTML page per recording (see docs/viewer.md)."""
