"""Perception: rings, pegs and the board from RGB-D by colour segmentation and RANSAC (Table I).

``detect(frame, ring_radius=...)`` is the entry point; see docs/perception.md.
"""

from ringseg.perception.detect import Detection, PerceptionConfig, config_for_scene, detect, detect_cloud

__all__ = ["Detection", "PerceptionConfig", "config_for_scene", "detect", "detect_cloud"]
