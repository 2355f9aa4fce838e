// ringseg replay viewer: the meshcat scene, posed from the Float32 tracks; camera presets; playback.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- data ----
const model = JSON.parse($("ringseg-model").textContent);
const anim = model.animation;
const buf = bytesFromBase64($("ringseg-tracks").textContent);
const data = new Float32Array(buf.buffer, buf.byteOffset, buf.byteLength / 4);
const nF = anim.n_frames, fps = anim.fps, t0 = anim.t0, t1 = anim.t1;
const frameTime = (i) => (i >= nF - 1 ? t1 : t0 + i / fps);

function sample(name, t) {  // linear interpolation of a track at time t; null when absent
  const tr = anim.tracks[name];
  if (!tr) return null;
  const w = tr.width;
  let i = Math.floor((t - t0) * fps + 1e-9);
  i = Math.max(0, Math.min(nF - 1, i));
  const j = Math.min(nF - 1, i + 1);
  const ta = frameTime(i), tb = frameTime(j);
  const a = tr.offset + i * w, b = tr.offset + j * w;
  const u = tb > ta ? Math.max(0, Math.min(1, (t - ta) / (tb - ta))) : 0;
  const out = new Array(w);
  for (let k = 0; k < w; k++) out[k] = u === 0 ? data[a + k] : data[a + k] * (1 - u) + data[b + k] * u;
  return out;
}
function samplePose(name, t) {
  const v = sample(name, t);
  if (v === null || v.some((x) => !Number.isFinite(x))) return null;
  const n = Math.hypot(v[3], v[4], v[5], v[6]) || 1;
  return [v.slice(0, 3), [v[3] / n, v[4] / n, v[5] / n, v[6] / n]];
}

// ---- meshcat ----
const viewer = new MeshCat.Viewer($("meshcat-pane"));
// meshcat sizes its pane to the whole window (on load, on resize, at its first frame): use our pane's
// size instead, and skip the canvas reallocation (and the extra frame) when the size did not change.
const setPaneSize = viewer.set_3d_pane_size.bind(viewer);
let paneSize = "";
viewer.set_3d_pane_size = (w, h) => {
  const pane = $("view");
  w = w === undefined ? pane.clientWidth : w;
  h = h === undefined ? pane.clientHeight : h;
  if (w + "x" + h === paneSize) return;
  paneSize = w + "x" + h;
  setPaneSize(w, h);
};
for (const c of JSON.parse($("ringseg-commands").textContent)) viewer.handle_command_bytearray(bytesFromBase64(c));
const node = (path) => viewer.scene_tree.find(path);

for (const a of model.arms) for (const j of a.joints) j.origin = Float64Array.from(j.origin);
const arms = model.arms.map((a) => ({
  spec: a,
  base: Float64Array.from(a.base),
  nodes: Object.fromEntries(a.links.map((l) => [l, node(["meshcat", a.name, "links", l])])),
  marker: node(["meshcat", a.name, "pivot"]),
}));
const rings = model.scene.rings.map((c) => ({ color: c, node: node(["meshcat", "rings", c]) }));
// Rings glow a little so their colour on screen stays theirs (pegs of the same colour are darker).
for (const r of rings) r.node.object.traverse((o) => {
  if (o.material && o.material.emissive) {
    const rgb = model.scene.ring_rgb[r.color];
    o.material.emissive.setRGB(0.35 * rgb[0], 0.35 * rgb[1], 0.35 * rgb[2]);
  }
});

function poseArm(arm, t) {
  const s = arm.spec;
  const q = sample(s.name + "/q", t);
  const pivot = samplePose(s.name + "/pivot", t);
  if (pivot) arm.marker.set_transform(poseMatrix(pivot[0], pivot[1]));
  arm.marker.object.visible = !!pivot;
  if (q === null) { for (const l in arm.nodes) arm.nodes[l].object.visible = false; return; }
  const values = {};
  s.actuated.forEach((n, k) => { values[n] = q[k]; });
  const T = { [s.root]: arm.base };
  for (const j of s.joints) {
    let v = 0;
    if (j.mimic) v = j.mimic.multiplier * (values[j.mimic.joint] || 0) + j.mimic.offset;
    else if (j.name in values) v = values[j.name];
    values[j.name] = v;
    T[j.child] = mul(mul(T[j.parent], j.origin), jointMotion(j.type, j.axis, v));
  }
  for (const l in arm.nodes) { arm.nodes[l].set_transform(T[l]); arm.nodes[l].object.visible = true; }
}

// ---- camera presets ----
function setCamera(pos, target, up, fov, near) {
  const cam = viewer.camera;
  cam.near = near || 0.01;  // a preset may clip what is nearer (the arms' bodies around the RGB-D camera)
  cam.position.set(...zup2three(pos));
  cam.up.set(...zup2three(up || [0, 0, 1]));
  if (fov) cam.fov = fov;
  viewer.controls.target.set(...zup2three(target));
  viewer.controls.update();
  cam.updateProjectionMatrix();
  viewer.set_dirty();
}
function applyPreset(name, keepFollow) {
  const p = model.scene.presets[name];
  if (!p) return;
  if (!keepFollow) follow = p.follow ? name : null;
  if (p.follow) {
    const piv = jawPivots()[p.follow];
    if (!piv) return;
    setCamera([piv[0] + p.offset[0], piv[1] + p.offset[1], piv[2] + p.offset[2]], piv, [0, 0, 1]);
  } else {
    setCamera(p.position, p.target, p.up, p.fov, p.near);
  }
}

function project(p) {  // board point (z up) -> page pixel coordinates of the 3-D view
  const cam = viewer.camera;
  cam.updateMatrixWorld();
  const v = zup2three(p).concat([1]);
  const m = mul(Float64Array.from(cam.projectionMatrix.elements), Float64Array.from(cam.matrixWorldInverse.elements));
  const c = [0, 1, 2, 3].map((r) => m[r] * v[0] + m[4 + r] * v[1] + m[8 + r] * v[2] + m[12 + r] * v[3]);
  const rect = viewer.renderer.domElement.getBoundingClientRect();
  return [rect.left + (c[0] / c[3] + 1) / 2 * rect.width, rect.top + (1 - c[1] / c[3]) / 2 * rect.height];
}
const resize = () => viewer.set_3d_pane_size();

// ---- playback: time, seek, play ----
let t = t0, playing = false, speed = 1, playlist = null, follow = null, readyMs = null;

function seek(time) {
  t = Math.max(t0, Math.min(t1, Number(time)));
  for (const a of arms) poseArm(a, t);
  for (const r of rings) {
    const p = samplePose("ring/" + r.color, t);
    r.node.object.visible = !!p;
    if (p) r.node.set_transform(poseMatrix(p[0], p[1]));
  }
  if (follow) applyPreset(follow, true);
  showPerception();
  $("slider").value = t;
  $("time").textContent = t.toFixed(2) + " s";
  cursor.style.left = (100 * (t - t0) / Math.max(1e-9, t1 - t0)) + "%";
  keepCursorInView();
  showLabels(writeState());
  showRingStatus();
  viewer.set_dirty();
}

let last = null;
function tick(now) {
  if (playing && last !== null) {
    let next = t + speed * Math.min(0.25, (now - last) / 1000);  // a stalled tab does not jump ahead
    if (playlist) {
      const cur = playlist.items[playlist.i];
      if (next >= cur.end) {
        playlist.i += 1;
        if (playlist.i >= playlist.items.length) { playlist = null; setPlaying(false); next = cur.end; }
        else next = playlist.items[playlist.i].start;
      }
    }
    if (next >= t1) { next = t1; setPlaying(false); }
    seek(next);
  }
  last = now;
  requestAnimationFrame(tick);
}
function setPlaying(p) {
  if (p && !playing) last = null;  // the clock starts at the next frame
  playing = p;
  $("play").textContent = p ? "Pause" : "Play";
  writeState();  // the state hook says what the page does now, not at the next frame
}
function playItems(items) {
  if (!items.length) return;
  playlist = { items: items, i: 0 };
  seek(items[0].start);
  setPlaying(true);
}
