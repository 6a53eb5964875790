// The 3D view of a team session: the lab's model (shapes on bodies) posed from the world's frames, zones by
// state, the warning light, each member's path ahead and labels; an orbit camera; a time slider.
// Data: window.VIEW3D_DATA (the self-contained file) or the server's /model and /frames (live: polled).
// A frame is [t, poses, joints, zones, light, paths, key] (protocols.view.ViewFrame as msgspec arrays); it
// lists only the bodies that moved since the frame before it, so each body keeps its own track of samples.
"use strict";

const ZONE_COLORS = {  // [floor patch, walls] by state
  free: [hexColor("#8fb8d8", 0.24), hexColor("#8fb8d8", 0.05)],
  occupied: [hexColor("#f0a030", 0.5), hexColor("#f0a030", 0.16)],
  violated: [hexColor("#e02828", 0.6), hexColor("#e02828", 0.28)] };
const PATH_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf"];
const GROUND = hexColor("#dedbd2"), GRID = hexColor("#c4c0b4"), SKY = [0.93, 0.94, 0.96, 1];
const SPEEDS = [0.25, 0.5, 1, 2, 4, 10, 30];
const POLL_MS = 500;  // the live page asks for new frames twice a second

const S = {  // the view's state
  model: null, frames: [], times: [], tracks: new Map(), meshes: [], ended: false, live: false,
  t: 0, playing: false, speed: 1, follow: false, dirty: true,
  cam: { yaw: -1.2, pitch: 0.85, dist: 10, target: [0, 0, 0.5] }, vp: null, bounds: null,
};

// ---- data ----------------------------------------------------------------------------------------------------
function setModel(m) {
  S.model = m;
  S.bodyIndex = new Map(m.bodies.map((b) => [b.name, b]));
  S.meshes = m.shapes.map((s) => ({ shape: s, mesh: R.mesh(Mesh.of(s.kind, s.size)), local: M4.pose(s.pose),
    color: hexColor(s.color) }));
  S.unit = { box: R.mesh(Mesh.box(1, 1, 1)), sphere: R.mesh(Mesh.sphere(1)), quad: R.mesh(Mesh.quad()) };
  S.members = [...new Set(m.bodies.map((b) => b.member).filter((x) => x))];
  const light = m.shapes.filter((s) => s.body === "light");
  S.lightAt = light.length ? lightTop(light) : null;
  fitCamera();
}

function lightTop(shapes) {  // where the warning light's lamp goes: on top of its body
  const b = S.bodyIndex.get("light"), top = Math.max(...shapes.map((s) => s.pose[2] + (s.kind === "box"
    ? s.size[2] : s.size[0])));
  return [b.pose[0], b.pose[1], b.pose[2] + top + 0.08];
}

function addFrames(list) {
  for (const f of list) {
    const i = S.frames.length, prev = i ? S.times[i - 1] : f[0];
    S.frames.push(f); S.times.push(f[0]);
    for (const [name, pose] of f[1]) {
      let tr = S.tracks.get(name);
      if (!tr) S.tracks.set(name, tr = { t: [], from: [], p: [] });
      tr.t.push(f[0]); tr.from.push(prev); tr.p.push(pose);
    }
  }
  touch();
}

function upper(arr, t) {  // the first index whose time is > t
  let lo = 0, hi = arr.length;
  while (lo < hi) { const mid = (lo + hi) >> 1; if (arr[mid] <= t) lo = mid + 1; else hi = mid; }
  return lo;
}

// A body's pose at t: its last sample, moving towards the next one from the frame before that sample (it was
// still until then, or that frame would have listed it).
function poseAt(name, t) {
  const b = S.bodyIndex.get(name), tr = S.tracks.get(name);
  if (!tr || b.static) return b.pose;
  const k = upper(tr.t, t);
  if (k === 0) return tr.p[0];
  if (k === tr.t.length) return tr.p[k - 1];
  const a = tr.p[k - 1], c = tr.p[k], t0 = Math.max(tr.from[k], tr.t[k - 1]);
  if (t <= t0) return a;
  const u = Math.min(1, (t - t0) / Math.max(tr.t[k] - t0, 1e-6));
  const sgn = a[3] * c[3] + a[4] * c[4] + a[5] * c[5] + a[6] * c[6] < 0 ? -1 : 1;
  const p = a.map((v, j) => j < 3 ? v + (c[j] - v) * u : v + (sgn * c[j] - v) * u);
  const l = Math.hypot(p[3], p[4], p[5], p[6]) || 1;
  for (let j = 3; j < 7; j++) p[j] /= l;
  return p;
}

function frameAt(t) { const i = upper(S.times, t) - 1; return i >= 0 ? S.frames[i] : null; }

// ---- camera ----------------------------------------------------------------------------------------------------
function fitCamera() {
  let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  const grow = (x, y) => {
    lo = [Math.min(lo[0], x), Math.min(lo[1], y)]; hi = [Math.max(hi[0], x), Math.max(hi[1], y)];
  };
  for (const b of S.model.bodies) grow(b.pose[0], b.pose[1]);
  for (const z of S.model.zones) { grow(z.lo[0], z.lo[1]); grow(z.hi[0], z.hi[1]); }
  S.bounds = { lo: [lo[0] - 1.5, lo[1] - 1.5], hi: [hi[0] + 1.5, hi[1] + 1.5] };
  const size = Math.max(hi[0] - lo[0], hi[1] - lo[1], 2);
  S.cam.target = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.4];
  S.cam.dist = size * 1.05 + 1.5;
  touch();
}

function eye() {
  const c = S.cam, cp = Math.cos(c.pitch);
  return [c.target[0] + c.dist * cp * Math.cos(c.yaw), c.target[1] + c.dist * cp * Math.sin(c.yaw),
    c.target[2] + c.dist * Math.sin(c.pitch)];
}

function bindMouse(canvas) {
  let drag = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    canvas.setPointerCapture(e.pointerId);
  });
  canvas.addEventListener("pointerup", () => { drag = null; });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y, c = S.cam;
    drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) {
      const k = c.dist * 0.0015, sy = Math.sin(c.yaw), cy = Math.cos(c.yaw);
      c.target[0] += k * (dx * sy + dy * -cy); c.target[1] += k * (-dx * cy + dy * -sy);
    } else {
      c.yaw -= dx * 0.008;
      c.pitch = Math.min(1.55, Math.max(0.05, c.pitch + dy * 0.006));
    }
    touch();
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    S.cam.dist = Math.min(200, Math.max(0.5, S.cam.dist * Math.exp(e.deltaY * 0.001)));
    touch();
  }, { passive: false });
}

// ---- drawing -----------------------------------------------------------------------------------------------------
function draw() {
  const canvas = R.gl.canvas, dpr = window.devicePixelRatio || 1;
  const w = Math.round(canvas.clientWidth * dpr), h = Math.round(canvas.clientHeight * dpr);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  S.vp = M4.mul(M4.perspective(0.8, w / Math.max(h, 1), 0.05, 500), M4.lookAt(eye(), S.cam.target, [0, 0, 1]));
  R.begin(w, h, S.vp, SKY);
  if (!S.model) return;
  const { lo, hi } = S.bounds, t = S.t, poses = new Map();
  const pose = (name) => poses.get(name) || poses.set(name, poseAt(name, t)).get(name);
  const cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2;
  R.draw(S.unit.box, M4.mul(M4.pose([cx, cy, -0.01, 1, 0, 0, 0]), scale((hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2,
    0.01)), GROUND);
  const grid = [];
  for (let x = Math.ceil(lo[0]); x <= hi[0]; x++) grid.push(x, lo[1], 0.001, x, hi[1], 0.001);
  for (let y = Math.ceil(lo[1]); y <= hi[1]; y++) grid.push(lo[0], y, 0.001, hi[0], y, 0.001);
  R.lines(grid, GRID);
  const drawn = new Set();
  for (const m of S.meshes) {
    R.draw(m.mesh, M4.mul(M4.pose(pose(m.shape.body)), m.local), m.color);
    drawn.add(m.shape.body);
  }
  const f = frameAt(t);
  if (f && f[5]) f[5].forEach(([member, pts]) => {
    if (pts.length > 1) R.lines(pts.flat(), hexColor(memberColor(member)), true);
  });
  if (f && S.lightAt && f[4] !== null) {
    const at = S.lightAt, m = M4.pose([...at, 1, 0, 0, 0]);
    R.draw(S.unit.sphere, M4.mul(m, scale(0.07, 0.07, 0.07)), f[4] ? hexColor("#ff3b1f") : hexColor("#4a4a4a"), !f[4]);
    if (f[4]) {  // its glow
      R.translucent(true);
      R.draw(S.unit.sphere, M4.mul(m, scale(0.2, 0.2, 0.2)), hexColor("#ff6a3d", 0.3), false);
      R.translucent(false);
    }
  }
  drawZones(f);
  S.drawnBodies = drawn.size;
  S.poses = poses;
  labels(pose);
}

function memberColor(member) { return PATH_COLORS[Math.max(0, S.members.indexOf(member)) % PATH_COLORS.length]; }

function scale(x, y, z) { const m = M4.ident(); m[0] = x; m[5] = y; m[10] = z; return m; }

// A zone: its floor patch and edges, and its walls when someone is inside (big translucent walls are most of a
// software renderer's draw: free zones go without).
function drawZones(f) {
  const states = new Map(f ? f[3].map((z) => [z[0], z]) : []);
  R.translucent(true);
  for (const z of S.model.zones) {
    const st = states.get(z.name), state = st && st[2] ? "violated" : st && st[1].length ? "occupied" : "free";
    const c = z.lo.map((v, i) => (v + z.hi[i]) / 2), hs = z.lo.map((v, i) => Math.max((z.hi[i] - v) / 2, 0.005));
    const [floor, walls] = ZONE_COLORS[state];
    const patch = M4.mul(M4.pose([c[0], c[1], z.lo[2] + 0.004, 1, 0, 0, 0]), scale(hs[0], hs[1], 1));
    R.draw(S.unit.quad, patch, floor, false);
    if (state !== "free") R.draw(S.unit.box, M4.mul(M4.pose([...c, 1, 0, 0, 0]), scale(...hs)), walls, false);
    const [a, b] = [z.lo, z.hi], e = [], corners = [[a[0], a[1]], [b[0], a[1]], [b[0], b[1]], [a[0], b[1]]];
    for (let i = 0; i < 4; i++) {
      const p = corners[i], q = corners[(i + 1) % 4];
      const lo = a[2] + 0.005;  // the floor edge, the top edge, the corner post
      e.push(p[0], p[1], lo, q[0], q[1], lo, p[0], p[1], b[2], q[0], q[1], b[2], p[0], p[1], lo, p[0], p[1], b[2]);
    }
    R.lines(e, state === "free" ? hexColor("#5a7fa0", 0.45) : [...walls.slice(0, 3), 0.9]);
  }
  R.translucent(false);
}

function toScreen(p) {  // world point -> CSS px in the page, or null behind the camera
  const c = M4.apply(S.vp, p), canvas = R.gl.canvas;
  if (c[3] <= 1e-6) return null;
  const r = canvas.getBoundingClientRect();
  return [r.left + (c[0] / c[3] * 0.5 + 0.5) * r.width, r.top + (0.5 - c[1] / c[3] * 0.5) * r.height];
}

function labels(pose) {
  const ov = document.getElementById("overlay"), ctx = ov.getContext("2d"), dpr = window.devicePixelRatio || 1;
  const w = Math.round(ov.clientWidth * dpr), h = Math.round(ov.clientHeight * dpr);
  if (ov.width !== w || ov.height !== h) { ov.width = w; ov.height = h; }
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = "13px system-ui, sans-serif"; ctx.textAlign = "center";
  const r = ov.getBoundingClientRect();
  for (const member of S.members) {
    let top = null;
    for (const b of S.model.bodies) if (b.member === member) {
      const p = pose(b.name);
      if (!top || p[2] > top[2]) top = p;
    }
    const s = top && toScreen([top[0], top[1], top[2] + 0.35]);
    if (!s) continue;
    const x = s[0] - r.left, y = s[1] - r.top, w = ctx.measureText(member).width + 10;
    ctx.fillStyle = "rgba(255,255,255,0.85)"; ctx.fillRect(x - w / 2, y - 15, w, 19);
    ctx.fillStyle = memberColor(member); ctx.fillText(member, x, y);
  }
}

// ---- time and controls --------------------------------------------------------------------------------------------
const $ = (id) => document.getElementById(id);
function start() { return S.times.length ? S.times[0] : 0; }
function end() { return S.times.length ? S.times[S.times.length - 1] : 0; }

function showTime() {
  const slider = $("slider");
  slider.min = start(); slider.max = end(); slider.value = S.t;
  $("time").textContent = `${S.t.toFixed(1)} s / ${end().toFixed(1)} s`;
  $("play").textContent = S.playing ? "⏸" : "▶";
  $("follow").checked = S.follow;
}

function seek(t) {
  S.t = Math.min(end(), Math.max(start(), t));
  touch();
  render();
}

function render() {
  draw();
  showTime();
  S.dirty = false;
  window.view3d.t = S.t;
  window.view3d.bodies = S.drawnBodies || 0;
  if (S.model && S.frames.length) window.view3d.ready = true;
}

// Drawing happens on demand (new frames, the mouse, the controls) and every animation frame while playing,
// never while the view is still: a draw costs a software renderer (Chromium without a GPU) about 0.1 CPU s at
// 1280x800, taken from the cores the team runs on. Following live, that is one draw a poll.
let last = 0, lastDraw = 0, pending = false;
function touch() { S.dirty = true; wake(); }
function wake() { if (!pending) { pending = true; requestAnimationFrame(tick); } }
function tick(now) {
  pending = false;
  const dt = Math.min(0.25, Math.max(0, (now - last) / 1000));
  last = now;
  if (S.follow) { if (S.t !== end()) { S.t = end(); S.dirty = true; } }
  else if (S.playing) {
    S.t = Math.min(end(), S.t + dt * S.speed);
    if (S.t >= end() && S.ended) S.playing = false;
    S.dirty = true;
  }
  if (S.dirty && now - lastDraw >= 40) { lastDraw = now; render(); }  // at most 25 draws a second
  if (S.playing || S.dirty) wake();
}

function bindControls() {
  const sel = $("speed");
  for (const s of SPEEDS) sel.add(new Option(`×${s}`, s, s === 1, s === 1));
  sel.onchange = () => { S.speed = +sel.value; };
  $("play").onclick = () => {
    S.follow = false;
    if (!S.playing && S.t >= end()) S.t = start();
    S.playing = !S.playing; last = performance.now(); touch();
  };
  $("slider").oninput = (e) => { S.follow = false; S.playing = false; seek(+e.target.value); };
  $("follow").onchange = (e) => { S.follow = e.target.checked; S.playing = false; touch(); };
  $("reset").onclick = () => { if (S.model) fitCamera(); };
  window.addEventListener("resize", () => { touch(); });
}

// ---- loading -------------------------------------------------------------------------------------------------------
async function poll() {
  try {
    const r = await (await fetch(`frames?since=${S.frames.length}`)).json();
    if (!R) start3d(!r.live);
    if (!S.model) {
      const m = await (await fetch("model")).json();
      if (m) { setModel(m); $("lab").textContent = `${m.lab} lab`; }
    }
    if (r.count < S.frames.length) { S.frames = []; S.times = []; S.tracks = new Map(); }  // a restarted world
    else if (S.model) addFrames(r.frames);
    S.ended = r.ended && !!S.model;
    if (r.live && !S.live) { S.live = true; S.follow = true; $("followbox").hidden = false; }
    if (S.ended && S.live && S.follow) { S.follow = false; S.t = end(); }  // the session ended: show its end
  } catch (e) { /* the server went away (the run ended): keep what we have */ }
  if (!S.ended) setTimeout(poll, POLL_MS);
  touch();
}

function start3d(antialias) {
  R = new Renderer($("scene"), antialias);
  bindMouse($("scene"));
  bindControls();
  wake();
}

let R;
window.view3d = { ready: false, t: 0, bodies: 0, seek: (t) => { S.follow = false; S.playing = false; seek(t); },
  project: (name) => (S.model && S.bodyIndex.has(name) && S.vp ? toScreen(poseAt(name, S.t).slice(0, 3)) : null) };

window.addEventListener("DOMContentLoaded", () => {
  const data = window.VIEW3D_DATA;
  if (!data) { poll(); return; }
  start3d(true);
  setModel(data.model); $("lab").textContent = `${data.model.lab} lab`;
  addFrames(data.frames); S.ended = true; S.t = start();
});
