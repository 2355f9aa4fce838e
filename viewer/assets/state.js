// ringseg replay viewer: the state hook (#ringseg-state, window.ringseg) tools and tests read.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

const stateEl = $("ringseg-state");

function jawPivots() {  // read back from the scene: the pivot link's node (board frame)
  const out = {};
  for (const a of arms) {
    const n = a.nodes[a.spec.pivot_link];
    if (n && n.object.visible) out[a.spec.name] = n.object.position.toArray();
    else if (a.marker.object.visible) out[a.spec.name] = a.marker.object.position.toArray();
  }
  return out;
}
function writeState() {
  const labels = {}, truth = {};
  for (const arm of tl.arms) { labels[arm] = labelAt(mainKind, arm, t); if (hasKind("true")) truth[arm] = labelAt("true", arm, t); }
  const ringsShown = {}, ringStatus = {};
  for (const c in (model.ring_status || {})) ringStatus[c] = statusAt(model.ring_status[c], t);
  for (const r of rings) ringsShown[r.color] = r.node.object.visible ? r.node.object.position.toArray() : null;
  stateEl.textContent = JSON.stringify({ ready: true, t: t, labels: labels, true_labels: truth,
    jaw_pivot: jawPivots(), rings: ringsShown, ring_status: ringStatus, playing: playing, ready_ms: readyMs,
    perception: snapShown >= 0 ? snaps[snapShown].t : null });
  return labels;
}

// ---- hooks for tools and tests ----
window.ringseg = { seek: (x) => { seek(x); viewer.render(); return writeState(); }, play: () => setPlaying(true),
  pause: () => setPlaying(false), camera: applyPreset, project: project, viewer: viewer, state: () => JSON.parse(stateEl.textContent) };
