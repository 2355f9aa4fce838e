"""Reading and writing execution traces: ROS 1 / ROS 2 / MCAP bags, JIGSAWS, CSV; camera frames.

See ``docs/io.md`` for formats, topic names, time base and limitations.
"""

from ringseg.io.cameras import rgbd_frame_at
from ringseg.io.csvtrace import read_csv, write_csv
from ringseg.io.jigsaws import read_jigsaws
from ringseg.io.recording import read_recording
from ringseg.io.writers import write_recording

__all__ = ["read_csv", "read_jigsaws", "read_recording", "rgbd_frame_at", "write_csv", "write_recording"]
