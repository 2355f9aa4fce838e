// ringseg replay viewer: the labels and ring statuses shown over the 3-D view.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- labels overlay ----
function buildOverlay() {
  const ov = $("overlay");
  for (const arm of tl.arms) {
    const row = el("div", "", null, ov);
    row.id = "label-" + arm;
    el("b", "", arm + " ", row);
    el("span", "act", "", row);
    el("span", "true", "", row);
  }
  if (Object.keys(model.ring_status || {}).length) el("div", "", null, ov).id = "ring-status";
}
function showLabels(labels) {
  for (const arm of tl.arms) {
    const el = $("label-" + arm);
    if (!el) continue;
    el.querySelector(".act").textContent = labels[arm];
    el.querySelector(".act").style.background = tl.colors[labels[arm]] || "#999";
    const tr = el.querySelector(".true");
    if (tr) tr.textContent = mainKind === "identified" && hasKind("true") ? "true: " + labelAt("true", arm, t) : "";
  }
}

function statusAt(runs, time) {  // runs: [[start, status], ...] sorted by start
  let lo = 0, hi = runs.length - 1, k = -1;
  while (lo <= hi) { const m = (lo + hi) >> 1; if (runs[m][0] <= time + 1e-9) { k = m; lo = m + 1; } else hi = m - 1; }
  return k >= 0 ? runs[k][1] : null;
}
function showRingStatus() {
  const box = $("ring-status");
  if (!box) return;
  box.textContent = "";
  for (const c in (model.ring_status || {})) {
    const st = statusAt(model.ring_status[c], t);
    const row = el("span", "ring", null, box);
    swatch(row, "rgb(" + model.scene.ring_rgb[c].map((v) => Math.round(255 * v)).join(",") + ")");
    row.appendChild(document.createTextNode(st === null ? "?" : st));
  }
}
