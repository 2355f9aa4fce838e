// ringseg replay viewer: tool-tip trails, the last model.trail.seconds of each arm's jaw-tip path,
// each point coloured by the arm's action in force at its time (identified, else true).
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- tool-tip trails ----
const THREE = MeshCat.THREE;
const trailCfg = model.trail || { seconds: 0, tip_offset: 0 };
const trailMax = Math.max(2, Math.ceil(trailCfg.seconds * fps) + 2);  // frames in the window, and t itself
const NO_CLASS_RGB = [0.6, 0.6, 0.6];
let trailsOn = trailCfg.seconds > 0;
const trailClasses = Object.keys(tl.colors);
const trailRgb = trailClasses.map((c) => { const k = new THREE.Color(tl.colors[c]); return [k.r, k.g, k.b]; });

function frameClasses(arm) {  // per animation frame: index into trailClasses of the action in force, -1: none
  const out = new Int16Array(nF).fill(-1);
  const segs = [];
  for (const b of tl.bands) if (b.kind === mainKind && b.arm === arm) segs.push(...b.segments);
  segs.sort((a, b) => a.start - b.start);  // later-starting segments overwrite: the latest-starting one wins
  for (const s of segs) {
    const c = trailClasses.indexOf(s.action);
    const i0 = Math.max(0, Math.ceil((s.start - t0) * fps - 1e-9)), i1 = Math.min(nF - 1, Math.floor((s.end - t0) * fps + 1e-9));
    for (let i = i0; i <= i1; i++) out[i] = c;
  }
  return out;
}
const trails = arms.filter((a) => anim.tracks[a.spec.name + "/pivot"]).map((a) => {
  const name = a.spec.name;
  const geom = new THREE.BufferGeometry();
  geom.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * trailMax), 3));
  geom.setAttribute("color", new THREE.BufferAttribute(new Float32Array(3 * trailMax), 3));
  geom.setDrawRange(0, 0);
  const group = new THREE.Group();
  group.add(new THREE.Line(geom, new THREE.LineBasicMaterial({ vertexColors: true })));
  group.add(new THREE.Points(geom, new THREE.PointsMaterial({ vertexColors: true, size: 4, sizeAttenuation: false })));
  const n = node(["meshcat", "trails", name]);
  n.set_object(group);
  return { arm: name, node: n, geom: geom, track: anim.tracks[name + "/pivot"], classes: frameClasses(name), count: 0 };
});

function tipOf(v, off) {  // pivot pose row x y z qx qy qz qw -> jaw tip: off along the tool's z axis
  const [x, y, z, w] = [v[3], v[4], v[5], v[6]];
  const n2 = x * x + y * y + z * z + w * w || 1;
  return [v[0] + off * 2 * (x * z + y * w) / n2, v[1] + off * 2 * (y * z - x * w) / n2,
    v[2] + off * (1 - 2 * (x * x + y * y) / n2)];
}
function showTrails() {
  for (const tr of trails) {
    tr.node.object.visible = trailsOn;
    if (!trailsOn) continue;
    const pos = tr.geom.attributes.position.array, col = tr.geom.attributes.color.array;
    const i1 = Math.min(nF - 1, Math.floor((t - t0) * fps + 1e-9));
    const i0 = Math.max(0, Math.ceil((t - trailCfg.seconds - t0) * fps - 1e-9));
    let k = 0;
    const put = (p, c) => {
      if (!p.every(Number.isFinite)) return;
      const rgb = c >= 0 ? trailRgb[c] : NO_CLASS_RGB;
      pos.set(p, 3 * k); col.set(rgb, 3 * k); k++;
    };
    for (let i = i0; i <= i1 && k < trailMax - 1; i++) {
      const a = tr.track.offset + 7 * i;
      put(tipOf(data.subarray(a, a + 7), trailCfg.tip_offset), tr.classes[i]);
    }
    const now = sample(tr.arm + "/pivot", t);
    if (now && t > frameTime(i1) + 1e-9) put(tipOf(now, trailCfg.tip_offset), tr.classes[i1]);
    tr.count = k;
    tr.geom.setDrawRange(0, k);
    tr.geom.attributes.position.needsUpdate = true;
    tr.geom.attributes.color.needsUpdate = true;
    tr.geom.computeBoundingSphere();
  }
}
function setTrails(on) {
  trailsOn = !!on && trailCfg.seconds > 0;
  showTrails();
  writeState();
  viewer.set_dirty();
}
