"""The fluent source of each --frames name: none, the recording's camera, the twin's renders or truth."""

from __future__ import annotations

import numpy as np
import pytest

from ringseg.core.errors import InputFileError, ParameterError, SceneError
from ringseg.fluents.arms import arm_states_at
from ringseg.fluents.compute import compute_fluents
from ringseg.fluents.kinematic import KinematicFluents
from ringseg.io import read_recording, write_recording
from ringseg.io.inputs import Inputs, load_inputs
from ringseg.io.scene import default_scene, write_scene
from ringseg.perception.recorded import RecordedFluents, recorded_source
from twin.example import example_trace
from twin.fluent_source import TwinFluents, fluent_sources


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A 1 s two-arm recording with camera frames at 0 and 0.5 s and the default scene beside it."""
    d = tmp_path_factory.mktemp("sources")
    trace, frames = example_trace(seconds=1.0, frames_hz=2.0)
    path = write_recording(trace, d / "run.bag", frames=frames)
    write_scene(default_scene(), d / "run.scene.json")
    return path


def test_each_frames_name_makes_its_source(recording):
    inputs = load_inputs([recording])
    assert fluent_sources(inputs, "none") == [None]
    assert [type(s) for s in fluent_sources(inputs, "recorded")] == [RecordedFluents]
    (twin,) = fluent_sources(inputs, "twin")
    (truth,) = fluent_sources(inputs, "truth")
    assert isinstance(twin, TwinFluents) and twin.render and twin.perceives
    assert isinstance(truth, TwinFluents) and not truth.render and not truth.perceives
    (kinematic,) = fluent_sources(inputs, "kinematic")
    assert isinstance(kinematic, KinematicFluents) and not kinematic.perceives
    with pytest.raises(ParameterError, match="expected one of recorded, twin, truth, kinematic, none"):
        fluent_sources(inputs, "camera")


def test_sources_that_cannot_be_made(tmp_path, recording):
    jigsaws = Inputs("jigsaws", [read_recording(recording)], ["trial"], [tmp_path])
    with pytest.raises(ParameterError, match="JIGSAWS has no scene: use --frames none"):
        fluent_sources(jigsaws, "twin")
    assert fluent_sources(jigsaws, "none") == [None]
    assert [type(s) for s in fluent_sources(jigsaws, "kinematic")] == [KinematicFluents]  # no scene needed
    trace, _ = example_trace(seconds=0.5, frames_hz=0)
    bare = write_recording(trace, tmp_path / "bare.bag")
    with pytest.raises(InputFileError, match="camera topics"):
        recorded_source(read_recording(bare), bare)
    with pytest.raises(SceneError, match="bare.scene.json"):
        fluent_sources(load_inputs([bare]), "truth")


def test_recorded_frames_and_times_with_no_frame_near(recording):
    source = fluent_sources(load_inputs([recording]), "recorded")[0]
    at_frame = source(0.5)
    assert source.frames == 1 and source.missing == 0 and at_frame is not None
    assert source(0.25) is None  # frames at 0 and 0.5 s: none within 0.1 s
    assert source.frames == 1 and source.missing == 1 and source.max_offset_s == 0.1


def test_truth_fluents_are_those_of_the_replayed_poses(recording):
    from twin.replay import replay

    trace = read_recording(recording)
    source = TwinFluents(trace, default_scene(), render=False)
    rep = replay(trace, default_scene(), progress=False)
    for t in (0.0, 0.333, 0.99):
        i = int(np.searchsorted(trace.time, t, side="right")) - 1
        assert source(t) == compute_fluents(rep.object_poses(i), arm_states_at(trace, t))
    assert source.frames == 3 and source.memory.filled_ == 0


def test_rendered_frames_are_made_in_one_replay_when_announced(recording):
    trace = read_recording(recording)
    source = TwinFluents(trace, default_scene(), render=True, noise=False)
    source.prefetch([0.2, 0.6])
    replayed = source.seconds_replay
    first = source(0.2)
    assert source.seconds_replay == replayed  # announced: no further replay
    assert ("on", "red", "grey0") in first  # the default layout: the red ring on grey0
    source(0.4)  # not announced: one more replay renders it
    assert source.seconds_replay > replayed and source.frames == 2
