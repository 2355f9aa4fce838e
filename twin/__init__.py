"""The digital twin: PSM arms and the ring-transfer board in headless PyBullet (see docs/twin.md)."""
