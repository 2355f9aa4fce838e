// ringseg replay viewer: the action gallery: each class's instances, played in turn.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.

// ---- gallery ----
function buildGallery() {
  const g = $("gallery");
  for (const cls of model.gallery) {
    const box = el("details", "class", null, g);
    box.dataset.action = cls.action;
    const sum = el("summary", "", null, box);
    swatch(sum, tl.colors[cls.action] || "#777");
    sum.appendChild(document.createTextNode(" " + cls.action + " (" + cls.instances.length + ")"));
    const bar = el("div", "", null, box);
    for (const kind of ["identified", "true"]) {
      const items = cls.instances.filter((x) => x.kind === kind);
      if (!items.length) continue;
      const btn = el("button", "play-" + kind, "play " + kind + " (" + items.length + ")", bar);
      btn.addEventListener("click", () => playItems(items));
    }
    const ol = el("ol", "", null, box);
    for (const x of cls.instances) {
      const li = el("li", x.kind + " " + x.status, x.arm + " " + x.kind + " " + x.start.toFixed(2) + "-" +
        x.end.toFixed(2) + " s" + (x.status !== "ok" ? " (" + x.status + ")" : ""), ol);
      li.addEventListener("click", () => playItems([x]));
    }
  }
}
