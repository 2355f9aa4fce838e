// ringseg replay viewer: DOM helpers, base64, 4x4 matrices.
// One part of the page's script: viewer/page.py inlines the parts (viewer.page.SCRIPTS) in order
// inside one function, so they share its scope.
// Everything the page needs is embedded; nothing is fetched. Text from recordings and results is
// only ever written with textContent / setAttribute (never innerHTML).
const $ = (id) => document.getElementById(id);
function el(tag, cls, text, parent) {  // a new element; text only ever as textContent
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined && text !== null) e.textContent = text;
  if (parent) parent.appendChild(e);
  return e;
}
function swatch(parent, color, cls) {
  const i = el("i", cls || "", null, parent);
  if (color) i.style.background = color;
  return i;
}

function bytesFromBase64(s) {
  const bin = atob(s.trim());
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

// ---- 4x4 column-major matrices (board frame, z up) ----
function mul(a, b) {
  const o = new Float64Array(16);
  for (let c = 0; c < 4; c++)
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
  return o;
}
function jointMotion(type, axis, q) {
  const m = new Float64Array(16);
  m[0] = m[5] = m[10] = m[15] = 1;
  if (type === "prismatic") {
    m[12] = axis[0] * q; m[13] = axis[1] * q; m[14] = axis[2] * q;
  } else if (type === "revolute" || type === "continuous") {
    const n = Math.hypot(axis[0], axis[1], axis[2]) || 1;
    const x = axis[0] / n, y = axis[1] / n, z = axis[2] / n;
    const c = Math.cos(q), s = Math.sin(q), t = 1 - c;
    m[0] = t * x * x + c; m[4] = t * x * y - s * z; m[8] = t * x * z + s * y;
    m[1] = t * x * y + s * z; m[5] = t * y * y + c; m[9] = t * y * z - s * x;
    m[2] = t * x * z - s * y; m[6] = t * y * z + s * x; m[10] = t * z * z + c;
  }
  return m;
}
function poseMatrix(p, q) {  // position xyz, quaternion xyzw -> column-major 4x4
  const [x, y, z, w] = q;
  const m = new Float64Array(16);
  m[0] = 1 - 2 * (y * y + z * z); m[4] = 2 * (x * y - z * w); m[8] = 2 * (x * z + y * w);
  m[1] = 2 * (x * y + z * w); m[5] = 1 - 2 * (x * x + z * z); m[9] = 2 * (y * z - x * w);
  m[2] = 2 * (x * z - y * w); m[6] = 2 * (y * z + x * w); m[10] = 1 - 2 * (x * x + y * y);
  m[12] = p[0]; m[13] = p[1]; m[14] = p[2]; m[15] = 1;
  return m;
}
const zup2three = (p) => [p[0], p[2], -p[1]];
