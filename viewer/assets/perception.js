// ringseg replay viewer: the perception overlay (the latest snapshot at or before t).
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- perception overlay: the latest snapshot at or before t ----
const snaps = model.perception || [];
const snapNodes = snaps.map((_, k) => node(["meshcat", "perception", String(k)]));
let perceptionOn = false, snapShown = -1;
function showPerception() {
  let k = -1;
  if (perceptionOn) for (let i = 0; i < snaps.length; i++) if (snaps[i].t <= t + 1e-9) k = i;
  snapNodes.forEach((n, i) => { n.object.visible = i === k; });
  snapShown = k;
  const box = $("perception-info");
  if (!box) return;
  box.textContent = "";
  if (k < 0) return;
  const s = snaps[k];
  el("b", "", "perception at " + s.t.toFixed(2) + " s (solid: detected, wire: true)", box);
  for (const kind of ["ring", "peg"]) {
    const ids = Object.keys(s.errors_mm).filter((id) => id.startsWith(kind + ":"));
    if (ids.length) el("div", "", kind + "s (error, mm): " + ids.map((id) => id.slice(kind.length + 1) + " " +
      s.errors_mm[id].toFixed(1)).join(", "), box);
  }
  for (const id of Object.keys(s.missing)) el("div", "missing", id + ": not found (" + s.missing[id] + ")", box);
}
