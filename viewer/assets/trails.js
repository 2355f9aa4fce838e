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
const TUBE_SIDES = 6, TUBE_RADIUS = 0.0008;  // a tube 1.6 mm thick: a few pixels wide in the overview
function tubeIndex(n) {  // quads between ring i and ring i + 1 of TUBE_SIDES vertices each
  const idx = new Uint32Array(6 * TUBE_SIDES * Math.max(0, n - 1));
  let k = 0;
  for (let i = 0; i + 1 < n; i++) for (let j = 0; j < TUBE_SIDES; j++) {
    const a = i * TUBE_SIDES + j, b = i * TUBE_SIDES + (j + 1) % TUBE_SIDES, c = a + TUBE_SIDES, d = b + TUBE_SIDES;
    idx.set([a, c, b, b, c, d], k); k += 6;
  }
  return idx;
}
const trails = arms.filter((a) => anim.tracks[a.spec.name + "/pivot"]).map((a) => {
  const name = a.spec.name;
  const geom = new THREE.BufferGeometry();
  geom.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * TUBE_SIDES * trailMax), 3));
  geom.setAttribute("color", new THREE.BufferAttribute(new Float32Array(3 * TUBE_SIDES * trailMax), 3));
  geom.setIndex(new THREE.BufferAttribute(tubeIndex(trailMax), 1));
  geom.setDrawRange(0, 0);
  const mesh = new THREE.Mesh(geom, new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.DoubleSide }));
  const n = node(["meshcat", "trails", name]);
  n.set_object(mesh);
  return { arm: name, node: n, geom: geom, track: anim.tracks[name + "/pivot"], classes: frameClasses(name), count: 0,
    pts: new Float64Array(3 * trailMax), rgb: new Float32Array(3 * trailMax) };
});

function tube(tr, k) {  // rings of TUBE_SIDES vertices around the k points' path, each in its point's colour
  const pos = tr.geom.attributes.position.array, col = tr.geom.attributes.color.array, P = tr.pts;
  let d = [0, 0, 1];
  for (let i = 0; i < k; i++) {
    const a = Math.max(0, i - 1), b = Math.min(k - 1, i + 1);
    const v = [P[3 * b] - P[3 * a], P[3 * b + 1] - P[3 * a + 1], P[3 * b + 2] - P[3 * a + 2]];
    const len = Math.hypot(v[0], v[1], v[2]);
    if (len > 1e-9) d = [v[0] / len, v[1] / len, v[2] / len];  // a still tool keeps the last direction
    const ref = Math.abs(d[2]) < 0.9 ? [0, 0, 1] : [1, 0, 0];
    let nx = d[1] * ref[2] - d[2] * ref[1], ny = d[2] * ref[0] - d[0] * ref[2], nz = d[0] * ref[1] - d[1] * ref[0];
    const nl = Math.hypot(nx, ny, nz); nx /= nl; ny /= nl; nz /= nl;
    const bx = d[1] * nz - d[2] * ny, by = d[2] * nx - d[0] * nz, bz = d[0] * ny - d[1] * nx;
    for (let j = 0; j < TUBE_SIDES; j++) {
      const th = 2 * Math.PI * j / TUBE_SIDES, c = TUBE_RADIUS * Math.cos(th), s = TUBE_RADIUS * Math.sin(th);
      const o = 3 * (i * TUBE_SIDES + j);
      pos[o] = P[3 * i] + c * nx + s * bx; pos[o + 1] = P[3 * i + 1] + c * ny + s * by; pos[o + 2] = P[3 * i + 2] + c * nz + s * bz;
      col[o] = tr.rgb[3 * i]; col[o + 1] = tr.rgb[3 * i + 1]; col[o + 2] = tr.rgb[3 * i + 2];
    }
  }
  tr.geom.setDrawRange(0, 6 * TUBE_SIDES * Math.max(0, k - 1));
  tr.geom.attributes.position.needsUpdate = true;
  tr.geom.attributes.color.needsUpdate = true;
  tr.geom.computeBoundingSphere();
}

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
    const i1 = Math.min(nF - 1, Math.floor((t - t0) * fps + 1e-9));
    const i0 = Math.max(0, Math.ceil((t - trailCfg.seconds - t0) * fps - 1e-9));
    let k = 0;
    const put = (p, c) => {
      if (!p.every(Number.isFinite)) return;
      tr.pts.set(p, 3 * k); tr.rgb.set(c >= 0 ? trailRgb[c] : NO_CLASS_RGB, 3 * k); k++;
    };
    for (let i = i0; i <= i1 && k < trailMax - 1; i++) {
      const a = tr.track.offset + 7 * i;
      put(tipOf(data.subarray(a, a + 7), trailCfg.tip_offset), tr.classes[i]);
    }
    const now = sample(tr.arm + "/pivot", t);
    if (now && t > frameTime(i1) + 1e-9) put(tipOf(now, trailCfg.tip_offset), tr.classes[i1]);
    tr.count = k;
    tube(tr, k);
  }
}
function setTrails(on) {
  trailsOn = !!on && trailCfg.seconds > 0;
  showTrails();
  writeState();
  viewer.set_dirty();
}
