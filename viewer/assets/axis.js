// ringseg replay viewer: the time axis under the bands: ticks, labels in seconds, the cursor's time.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- time axis ----
const TICK_MIN_PX = 64;  // labels at least this far apart (a "600 s" label is about 40 px wide)
let axisTrack = null, cursorTime = null, tickStep = null;

function niceStep(raw) {  // the smallest 1, 2 or 5 x 10^k seconds >= raw
  const p = Math.pow(10, Math.floor(Math.log10(Math.max(raw, 1e-6))));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw - 1e-12) return m * p;
  return 10 * p;
}
function tickLabel(x, step) {
  const digits = step >= 1 ? 0 : Math.min(3, Math.ceil(-Math.log10(step) - 1e-9));
  return x.toFixed(digits) + " s";
}
function axisRow(span) {  // the row under the bands; its ticks are placed by drawTicks
  const row = el("div", "band axis");
  el("div", "band-name", "time", row);
  axisTrack = el("div", "track axis-track", null, row);
  axisTrack.addEventListener("click", (e) => {
    const r = axisTrack.getBoundingClientRect();
    seek(t0 + span * (e.clientX - r.left) / r.width);
  });
  cursorTime = el("span", "cursor-time", null, axisTrack);
  return row;
}
function drawTicks() {  // ticks for the track's width on screen (zoom widens it: more ticks)
  if (!axisTrack) return;
  const span = Math.max(1e-9, t1 - t0), width = axisTrack.clientWidth;
  if (!width) return;
  const step = niceStep(span * TICK_MIN_PX / width);
  if (step === tickStep) return;
  tickStep = step;
  for (const old of axisTrack.querySelectorAll(".tick")) old.remove();
  const first = Math.ceil((t0 - 1e-9) / step) * step;
  for (let k = 0, x = first; x <= t1 + 1e-9; k++, x = first + k * step) {
    const tick = el("div", "tick", null, null);
    tick.style.left = (100 * (x - t0) / span) + "%";
    tick.dataset.t = String(Number(x.toFixed(6)));
    const label = el("span", "", tickLabel(x, step), tick);
    if (x - t0 > span - step / 2) label.style.transform = "translateX(-100%)";  // the last label ends at its tick
    axisTrack.insertBefore(tick, cursorTime);
  }
}
function showAxisCursor() {
  if (!cursorTime) return;
  cursorTime.textContent = t.toFixed(2) + " s";
  const f = (t - t0) / Math.max(1e-9, t1 - t0);
  cursorTime.style.left = (100 * f) + "%";
  cursorTime.style.transform = "translateX(" + (-100 * f) + "%)";  // stays inside the track at both ends
}
