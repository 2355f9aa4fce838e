// ringseg replay viewer: the controls, then the page built and first drawn.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- controls ----
function buildControls() {
  const slider = $("slider");
  slider.min = t0; slider.max = t1; slider.step = 1 / fps;
  slider.addEventListener("input", () => { playlist = null; seek(Number(slider.value)); });
  $("play").addEventListener("click", () => { playlist = null; if (!playing && t >= t1) seek(t0); setPlaying(!playing); });
  $("speed").addEventListener("change", (e) => { speed = Number(e.target.value); });
  $("zoom").addEventListener("change", (e) => setZoom(e.target.value));
  $("next-error").addEventListener("click", () => jumpError(1));
  $("prev-error").addEventListener("click", () => jumpError(-1));
  $("next-error").disabled = $("prev-error").disabled = errorStarts.length === 0;
  if (snaps.length) {
    const lab = el("label", "", null, $("controls"));
    const cb = el("input", "", null, lab);
    cb.type = "checkbox"; cb.id = "perception";
    lab.appendChild(document.createTextNode(" perception (" + snaps.length + ")"));
    cb.addEventListener("change", () => { perceptionOn = cb.checked; showPerception(); writeState(); viewer.set_dirty(); });
  }
  const cams = $("cameras");
  for (const name of Object.keys(model.scene.presets)) {
    const b = document.createElement("button");
    b.textContent = name;
    b.addEventListener("click", () => { applyPreset(name); viewer.set_dirty(); });
    cams.appendChild(b);
  }
  bindKeys();
}

function hashTime() {
  const m = /(?:^#|&)t=([-+0-9.eE]+)/.exec(location.hash);
  return m ? Number(m[1]) : null;
}

buildOverlay();
buildTimeline();
buildGallery();
buildControls();
applyPreset("overview");
window.addEventListener("hashchange", () => { const h = hashTime(); if (h !== null) seek(h); });
resize();
const h = hashTime();
seek(h !== null && Number.isFinite(h) ? h : t0);
viewer.render();
readyMs = performance.now();  // from navigation start: parse, decode, scene built, first frame drawn
writeState();
document.body.classList.add("ready");
requestAnimationFrame(tick);
