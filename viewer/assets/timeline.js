// ringseg replay viewer: the bands of identified and true segments, the cursor, zoom, errors, keys.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- labels ----
const tl = model.timeline;
function labelAt(kind, arm, t) {
  let best = null;
  for (const b of tl.bands) if (b.kind === kind && b.arm === arm)
    for (const s of b.segments) if (s.start <= t && t <= s.end && (!best || s.start >= best.start)) best = s;
  return best ? best.action : tl.no_label;
}
const hasKind = (k) => tl.bands.some((b) => b.kind === k);
const mainKind = hasKind("identified") ? "identified" : "true";

// ---- timeline ----
const timeline = $("timeline");
const cursor = document.createElement("div");
cursor.className = "cursor";
function segTitle(s, kind, arm) {
  const parts = [arm, kind, s.action];
  if (s.object) parts.push(s.object + (s.color ? " " + s.color : ""));
  parts.push(s.start.toFixed(2) + "-" + s.end.toFixed(2) + " s");
  if (s.status !== "ok") parts.push(s.status);
  if (s.note) parts.push(s.note);
  return parts.join(" | ");
}
function buildTimeline() {
  const span = Math.max(1e-9, t1 - t0);
  const lanes = document.createElement("div");
  lanes.className = "lanes";
  for (const b of tl.bands) {
    const row = document.createElement("div");
    row.className = "band " + b.kind;
    const name = document.createElement("div");
    name.className = "band-name";
    name.textContent = b.arm + " " + (b.kind === "true" ? "true" : "identified");
    const track = document.createElement("div");
    track.className = "track";
    track.addEventListener("click", (e) => {
      const r = track.getBoundingClientRect();
      seek(t0 + span * (e.clientX - r.left) / r.width);
    });
    for (const s of b.segments) {
      const el = document.createElement("div");
      el.className = "seg " + s.status;
      el.style.left = (100 * (s.start - t0) / span) + "%";
      el.style.width = Math.max(0.05, 100 * (s.end - s.start) / span) + "%";
      el.style.background = tl.colors[s.action] || "#777";
      el.setAttribute("title", segTitle(s, b.kind, b.arm));
      el.dataset.start = String(s.start);
      el.addEventListener("click", (e) => { e.stopPropagation(); setPlaying(false); playlist = null; seek(s.start); });
      track.appendChild(el);
    }
    row.appendChild(name);
    row.appendChild(track);
    lanes.appendChild(row);
  }
  const legend = el("div", "legend");
  for (const a in tl.colors) {
    const k = el("span", "key", null, legend);
    swatch(k, tl.colors[a]);
    k.appendChild(document.createTextNode(a));
  }
  for (const [cls, text] of [["misclassified", "misclassified"], ["missed", "missed"], ["unmatched", "no true segment"]]) {
    const k = el("span", "key", null, legend);
    swatch(k, null, "seg " + cls);
    k.appendChild(document.createTextNode(text));
  }
  const cursorLane = document.createElement("div");
  cursorLane.className = "cursor-lane";
  cursorLane.appendChild(cursor);
  lanes.appendChild(cursorLane);
  el("div", "lanes-scroll", null, timeline).appendChild(lanes);
  timeline.appendChild(legend);
  el("div", "summary", summary(), timeline);
}

// zoom: the lanes get wider than the panel, which scrolls; the cursor is kept in view
let zoom = 1;
function setZoom(z) {
  zoom = Math.max(1, Number(z) || 1);
  timeline.querySelector(".lanes").style.width = (100 * zoom) + "%";
  keepCursorInView(true);
}
function keepCursorInView(center) {
  if (zoom === 1) return;
  const lanes = timeline.querySelector(".lanes"), box = timeline.querySelector(".lanes-scroll");
  const x = 120 + (lanes.clientWidth - 120) * (t - t0) / Math.max(1e-9, t1 - t0);
  const left = box.scrollLeft, w = box.clientWidth;
  if (center || x < left + 130 || x > left + w - 20) box.scrollLeft = x - w / 2;
}

// errors: misclassified, unmatched and missed segments in time order
const errorStarts = [...new Set(tl.bands.flatMap((b) => b.segments.filter((x) => x.status !== "ok")
  .map((x) => x.start)))].sort((a, b) => a - b);
function jumpError(dir) {
  const next = dir > 0 ? errorStarts.find((x) => x > t + 1e-6)
    : [...errorStarts].reverse().find((x) => x < t - 1e-6);
  if (next === undefined) return;
  setPlaying(false); playlist = null;
  seek(next);
}
function summary() {
  const c = tl.counts || {}, parts = [];
  const n = (k) => c[k] || 0;
  const ident = Object.keys(c).filter((k) => k.startsWith("identified:")).reduce((a, k) => a + c[k], 0);
  if (ident) parts.push(ident + " identified segments: " + n("identified:misclassified") + " misclassified, " +
    n("identified:unmatched") + " without a true segment");
  const truth = Object.keys(c).filter((k) => k.startsWith("true:")).reduce((a, k) => a + c[k], 0);
  if (truth) parts.push(truth + " true: " + n("true:missed") + " missed");
  return parts.join("; ");
}

function bindKeys() {  // arrows: frame step, space: play/pause, n/p: next/previous error
  document.addEventListener("keydown", (e) => {
    if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      e.preventDefault();
      setPlaying(false); playlist = null;
      const i = Math.round((t - t0) * fps) + (e.key === "ArrowRight" ? 1 : -1);
      seek(frameTime(Math.max(0, Math.min(nF - 1, i))));
    } else if (e.key === "n" || e.key === "p") {
      jumpError(e.key === "n" ? 1 : -1);
    } else if (e.key === " ") {
      e.preventDefault(); $("play").click();
    }
  });
}
