"""Identification reproduces its golden summary (tests/golden/evaluate_golden.json) number for number.

The golden file holds ``ringseg evaluate --json`` on the twin's Tests A, B and C (seed 0, truth and
twin frames), the authors' pre-cut segments and JIGSAWS Knot_Tying, in both modes, timing fields
aside. A change that moves any of these numbers must say so by regenerating the file
(``python3 tests/golden/golden.py write``) in the same commit.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent / "golden"))
import golden  # noqa: E402

from conftest import shared_path, twin_dataset  # noqa: E402

EXPECTED = json.loads(golden.GOLDEN.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("group", [pytest.param(g, marks=pytest.mark.xdist_group(f"golden-{g}"))
                                   for g in golden.GROUPS])
def test_evaluate_reproduces_the_golden_summary(group, tmp_path_factory):
    if group == "authors":
        shared_path("ring_transfer_segments")
    elif group == "jigsaws-knot-tying":
        shared_path("jigsaws", "Knot_Tying")
    kind = group.split("/")[0]
    datasets = twin_dataset(tmp_path_factory, kind, seed=0).parent if kind in golden.DATASETS else None
    got = golden.compute_group(datasets, group)
    assert sorted(got) == sorted(k for k in EXPECTED if k.startswith(group + "/"))
    for name, summary in got.items():
        assert json.loads(json.dumps(summary)) == EXPECTED[name], name
