"""The viewer draws the Classic PSM's meshes: OBJ reading, the page's commands, and the drawn page in Chromium."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import need_chromium

from ringseg.core.errors import InputFileError
from twin import robot as rb
from viewer import browser
from viewer.meshes import read_obj
from viewer.scene import arm_model

MESH_DIR = rb.PSM_URDF.parent / "meshes" / "psm"


def test_obj_reader_fans_polygons_and_refuses_bad_files(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("# a unit square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1 -1//1\n")
    V, F = read_obj(p)
    assert V.shape == (4, 3) and F.tolist() == [[0, 1, 2], [0, 2, 3]]
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(InputFileError, match="bad.obj: expected triangles"):
        read_obj(tmp_path / "bad.obj")
    with pytest.raises(InputFileError, match="cannot read the mesh"):
        read_obj(tmp_path / "none.obj")


def test_vendored_meshes_read_as_their_triangle_counts():
    for p in sorted(MESH_DIR.glob("*.obj")):
        V, F = read_obj(p)
        assert len(F) == sum(1 for line in p.read_text().splitlines() if line.startswith("f ")), p.name
        assert np.abs(V).max() < 0.6  # metres


def test_arm_model_embeds_every_mesh_visual_as_triangles():
    model = arm_model(rb.PSM_URDF, "PSM1", np.eye(4), rb.JAW_PIVOT_LINK)
    meshes = [c for c in model.commands if c["type"] == "set_object" and c["object"]["geometries"][0]["type"] == "BufferGeometry"]
    assert len(meshes) == 13
    n_tri = sum(len(c["object"]["geometries"][0]["data"]["index"]["array"].data) // 12 for c in meshes)  # uint32
    assert n_tri == sum(len(read_obj(p)[1]) for p in MESH_DIR.glob("*.obj")) + len(read_obj(MESH_DIR / "tip_006.obj")[1])
    assert all(c["object"]["materials"][0]["flatShading"] is True for c in meshes)
    # the primitive arm still draws as primitives
    prim = arm_model(rb.PSM_CAMERA_URDF, "PSM1", np.eye(4), rb.JAW_PIVOT_LINK)
    assert not [c for c in prim.commands if c["type"] == "set_object"
                and c["object"]["geometries"][0]["type"] == "BufferGeometry"]


def test_a_mesh_url_is_refused(tmp_path):
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "psm").symlink_to(MESH_DIR)
    bad = tmp_path / "psm.urdf"
    bad.write_text(rb.PSM_URDF.read_text().replace('filename="meshes/psm/PSM_yaw.obj"',
                                                    'filename="package://dvrk_model/PSM_yaw.dae"'))
    with pytest.raises(InputFileError, match="expected OBJ mesh files relative to the URDF"):
        arm_model(bad, "PSM1", np.eye(4), rb.JAW_PIVOT_LINK)


#: every mesh (``v<k>`` under ``/meshcat/<arm>/links/<link>``) the three.js scene holds, with its vertex count
MESHES_JS = """
const out = {};
window.ringseg.viewer.scene.traverse(o => {
  if (!o.isMesh || !o.geometry || !o.geometry.attributes.position) return;
  const names = [];
  for (let p = o; p; p = p.parent) names.push(p.name);
  out[names.reverse().join('/')] = o.geometry.attributes.position.count;
});
return out;
"""


@pytest.mark.browser
def test_the_page_draws_the_arm_meshes(tmp_path):
    import cv2

    from tests.test_viewer_page import two_arm_input
    from viewer.page import write_page

    need_chromium()
    path = tmp_path / "replay.html"
    write_page(path, two_arm_input())
    with browser.chromium(800, 600) as d:
        d.get(path.as_uri() + "#t=1.0")
        browser.wait_ready(d)
        d.execute_script("window.ringseg.camera('overview'); window.ringseg.viewer.render()")
        meshes = d.execute_script(MESHES_JS)
        shots = []
        for visible in (True, False):
            d.execute_script("for (const a of ['PSM1', 'PSM2']) window.ringseg.viewer.scene_tree.find(['meshcat', a])"
                             ".set_property(['visible'], arguments[0]); window.ringseg.viewer.render()", visible)
            png = np.frombuffer(d.get_screenshot_as_png(), np.uint8)
            shots.append(cv2.imdecode(png, cv2.IMREAD_COLOR).astype(int))
        errors = browser.console_errors(d)
    assert errors == []
    for arm in ("PSM1", "PSM2"):
        for link in ("rcm", "yaw_link", "pitch_2_link", "pitch_4_link", "carriage_link", "insertion_link", "jaw_1_link"):
            counts = [n for k, n in meshes.items() if f"/{arm}/links/{link}/" in k]
            assert counts and max(counts) >= 100, f"{arm} {link}: {counts}"
    # the arms drawn change a large part of the overview (their pixels, not just their outline)
    changed = (np.abs(shots[0] - shots[1]).sum(axis=-1) > 30).sum()
    assert changed > 5000, changed
