// Cairn fleet view: one page fed by server-sent events from cairn-view (/events).
// The first event ("snapshot") builds everything; each "update" event is one batch of changes.
// The map is kept as one small canvas per 64x64 tile, drawn under the current zoom and pan.
"use strict";

const TRAIL_POINTS = 2000;
const COVERAGE_POINTS = 7200;
const COLORS = ["#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6",
  "#bfef45", "#fabed4", "#469990", "#dcbeff", "#9a6324", "#fffac8", "#800000", "#aaffc3"];
// Unknown, free, occupied, as RGBA.
const SHADES = [[128, 128, 128, 255], [245, 245, 245, 255], [20, 20, 20, 255]];

const view = {
  resolution: 0.05, tileSize: 64,
  tiles: new Map(),      // "tx,ty" -> {tx, ty, canvas}
  robots: new Map(),     // id -> robot record from the server
  trails: new Map(),     // id -> [[x, y], ...]
  bids: new Map(),       // id -> targets
  assignment: null,
  coverage: [],          // {t, known_m2, fraction}
  counters: {},
  selected: null,
  // Screen transform: pixel = (world - centre) * scale + canvas centre; y up.
  cx: 0, cy: 0, scale: 40, userMoved: false,
  dirty: true, frames: 0, snapshots: 0, updates: 0,
  drawnStamps: [],       // stamps of the tiles changed since the last frame
  bounds: null,          // world bounds of the tiles, metres
};

window.cairnLatency = [];
const canvas = document.getElementById("map");
const ctx = canvas.getContext("2d");
const stats = document.getElementById("stats");

function colorOf(id) { return COLORS[id % COLORS.length]; }

function decodeTile(u) {
  const n = view.tileSize;
  const bytes = atob(u.cells);
  let t = view.tiles.get(u.tx + "," + u.ty);
  if (!t) {
    const c = document.createElement("canvas");
    c.width = n; c.height = n;
    t = { tx: u.tx, ty: u.ty, canvas: c };
    view.tiles.set(u.tx + "," + u.ty, t);
    growBounds(u.tx, u.ty);
  }
  const g = t.canvas.getContext("2d");
  const img = g.createImageData(n, n);
  for (let k = 0; k < n * n && k < bytes.length; k++) {
    // Cell k is (k % n, k / n) with row 0 at the bottom; image row 0 is the top.
    const x = k % n, y = n - 1 - Math.floor(k / n);
    const s = SHADES[bytes.charCodeAt(k)] || SHADES[0];
    img.data.set(s, (y * n + x) * 4);
  }
  g.putImageData(img, 0, 0);
  compose(t.tx, t.ty, img);
}

// All tiles in one canvas at one pixel per cell, so a frame is one drawImage however many tiles
// there are. It covers the tiles seen so far plus a margin and grows (copying itself) when a
// tile lands outside; beyond COMPOSITE_MAX cells a side the page draws tile by tile instead.
const COMPOSITE_MAX = 8192;
const composite = { canvas: null, x0: 0, y0: 0, w: 0, h: 0, off: false };

function compose(tx, ty, img) {
  if (composite.off) return;
  const n = view.tileSize;
  const cx0 = tx * n, cy0 = ty * n;
  const c = composite;
  if (!c.canvas || cx0 < c.x0 || cy0 < c.y0 || cx0 + n > c.x0 + c.w || cy0 + n > c.y0 + c.h) {
    const margin = 4 * n;
    const x0 = Math.min(c.canvas ? c.x0 : cx0, cx0 - margin), y0 = Math.min(c.canvas ? c.y0 : cy0, cy0 - margin);
    const x1 = Math.max(c.canvas ? c.x0 + c.w : cx0 + n, cx0 + n + margin);
    const y1 = Math.max(c.canvas ? c.y0 + c.h : cy0 + n, cy0 + n + margin);
    if (x1 - x0 > COMPOSITE_MAX || y1 - y0 > COMPOSITE_MAX) { composite.off = true; c.canvas = null; return; }
    const next = document.createElement("canvas");
    next.width = x1 - x0; next.height = y1 - y0;
    const g = next.getContext("2d");
    g.fillStyle = "rgb(128,128,128)"; g.fillRect(0, 0, next.width, next.height);
    if (c.canvas) g.drawImage(c.canvas, c.x0 - x0, (y1) - (c.y0 + c.h));
    Object.assign(c, { canvas: next, x0, y0, w: x1 - x0, h: y1 - y0 });
  }
  c.canvas.getContext("2d").putImageData(img, cx0 - c.x0, (c.y0 + c.h) - (cy0 + n));
}

function growBounds(tx, ty) {
  const m = view.tileSize * view.resolution;
  const b = { x0: tx * m, y0: ty * m, x1: (tx + 1) * m, y1: (ty + 1) * m };
  if (!view.bounds) view.bounds = b;
  else {
    view.bounds.x0 = Math.min(view.bounds.x0, b.x0); view.bounds.y0 = Math.min(view.bounds.y0, b.y0);
    view.bounds.x1 = Math.max(view.bounds.x1, b.x1); view.bounds.y1 = Math.max(view.bounds.y1, b.y1);
  }
}

function reset() {
  Object.assign(composite, { canvas: null, x0: 0, y0: 0, w: 0, h: 0, off: false });
  view.tiles.clear(); view.robots.clear(); view.trails.clear(); view.bids.clear();
  view.assignment = null; view.coverage = []; view.counters = {}; view.bounds = null;
}

function apply(u) {
  switch (u.type) {
    case "grid": view.resolution = u.resolution; view.tileSize = u.tile_size; break;
    case "tile": decodeTile(u); if (u.stamp > 1e9) view.drawnStamps.push(u.stamp); break;
    case "robot": view.robots.set(u.id, u); break;
    case "trail": {
      let t = view.trails.get(u.robot);
      if (!t) { t = []; view.trails.set(u.robot, t); }
      t.push([u.x, u.y]);
      if (t.length > TRAIL_POINTS) t.shift();
      break;
    }
    case "trails": view.trails.set(u.robot, u.points); break;
    case "bids": view.bids.set(u.robot, u.targets); break;
    case "assignment": view.assignment = u; break;
    case "coverage":
      view.coverage.push(u);
      if (view.coverage.length > COVERAGE_POINTS) view.coverage.shift();
      break;
    case "counters": view.counters = u.counters; break;
  }
}

function connect() {
  const es = new EventSource("events");
  const conn = document.getElementById("conn");
  es.addEventListener("open", () => { conn.dataset.state = "open"; conn.textContent = "live"; });
  es.addEventListener("error", () => { conn.dataset.state = "closed"; conn.textContent = "reconnecting…"; });
  es.addEventListener("snapshot", (e) => {
    reset();
    for (const u of JSON.parse(e.data)) apply(u);
    view.snapshots++; view.dirty = true; view.panelDirty = true;
  });
  es.addEventListener("update", (e) => {
    for (const u of JSON.parse(e.data)) apply(u);
    view.updates++; view.dirty = true; view.panelDirty = true;
  });
}

// ---- drawing -------------------------------------------------------------------------------

function resize() {
  const r = canvas.getBoundingClientRect();
  const w = Math.max(1, Math.round(r.width)), h = Math.max(1, Math.round(r.height));
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; view.dirty = true; }
}

function fit() {
  const b = view.bounds;
  if (!b) return;
  view.cx = (b.x0 + b.x1) / 2; view.cy = (b.y0 + b.y1) / 2;
  const sx = canvas.width / Math.max(1e-3, b.x1 - b.x0), sy = canvas.height / Math.max(1e-3, b.y1 - b.y0);
  view.scale = Math.max(0.01, 0.95 * Math.min(sx, sy));
}

function toScreen(x, y) {
  return [(x - view.cx) * view.scale + canvas.width / 2, canvas.height / 2 - (y - view.cy) * view.scale];
}

function toWorld(px, py) {
  return [(px - canvas.width / 2) / view.scale + view.cx, view.cy - (py - canvas.height / 2) / view.scale];
}

function poseOf(r) { return r.pose || r.truth; }

function draw() {
  resize();
  if (!view.userMoved) fit();
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#808080";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.imageSmoothingEnabled = false;
  const m = view.tileSize * view.resolution;
  const [wx0, wy1] = toWorld(0, 0), [wx1, wy0] = toWorld(canvas.width, canvas.height);
  if (composite.canvas) {
    const res = view.resolution;
    const [sx, sy] = toScreen(composite.x0 * res, (composite.y0 + composite.h) * res);
    ctx.drawImage(composite.canvas, sx, sy, composite.w * res * view.scale, composite.h * res * view.scale);
  }
  for (const t of composite.canvas ? [] : view.tiles.values()) {
    const x0 = t.tx * m, y0 = t.ty * m;
    if (x0 > wx1 || x0 + m < wx0 || y0 > wy1 || y0 + m < wy0) continue;
    const [sx, sy] = toScreen(x0, y0 + m);
    const size = m * view.scale;
    ctx.drawImage(t.canvas, sx, sy, size + 0.5, size + 0.5);
  }
  // Bid targets: small hollow squares in the bidder's colour.
  for (const [id, targets] of view.bids) {
    ctx.strokeStyle = colorOf(id);
    ctx.lineWidth = 1;
    // One path per robot: a stroke per square costs more than the squares.
    ctx.beginPath();
    for (const t of targets) {
      const [x, y] = toScreen(t.viewpoint[0], t.viewpoint[1]);
      ctx.rect(x - 3, y - 3, 6, 6);
    }
    ctx.stroke();
  }
  // Trajectories.
  for (const [id, pts] of view.trails) {
    if (pts.length < 2) continue;
    ctx.strokeStyle = colorOf(id);
    ctx.globalAlpha = 0.6;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    pts.forEach((p, i) => { const [x, y] = toScreen(p[0], p[1]); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
    ctx.stroke();
    ctx.globalAlpha = 1;
  }
  // Assignment: a dashed line from each assigned robot to its viewpoint.
  let lines = 0;
  if (view.assignment) {
    ctx.setLineDash([6, 4]);
    ctx.lineWidth = 2;
    for (const e of view.assignment.entries) {
      const r = view.robots.get(e.robot);
      const p = r && poseOf(r);
      if (!p || !r.alive) continue;
      const [x0, y0] = toScreen(p[0], p[1]), [x1, y1] = toScreen(e.viewpoint[0], e.viewpoint[1]);
      ctx.strokeStyle = colorOf(e.robot);
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      ctx.beginPath(); ctx.arc(x1, y1, 5, 0, 2 * Math.PI); ctx.stroke();
      lines++;
    }
    ctx.setLineDash([]);
  }
  // Robots: alive ones as a heading triangle, lost ones as a grey cross at their last pose.
  const drawn = [];
  for (const r of view.robots.values()) {
    const p = poseOf(r);
    if (!p) continue;
    const [x, y] = toScreen(p[0], p[1]);
    if (!r.alive) {
      ctx.strokeStyle = "#555"; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(x - 5, y - 5); ctx.lineTo(x + 5, y + 5); ctx.moveTo(x + 5, y - 5); ctx.lineTo(x - 5, y + 5); ctx.stroke();
      continue;
    }
    const a = -p[2], s = Math.max(7, 0.25 * view.scale);
    ctx.fillStyle = colorOf(r.id);
    ctx.strokeStyle = r.id === view.selected ? "#fff" : "#000";
    ctx.lineWidth = r.id === view.selected ? 3 : 1;
    ctx.beginPath();
    ctx.moveTo(x + s * Math.cos(a), y + s * Math.sin(a));
    ctx.lineTo(x + 0.6 * s * Math.cos(a + 2.5), y + 0.6 * s * Math.sin(a + 2.5));
    ctx.lineTo(x + 0.6 * s * Math.cos(a - 2.5), y + 0.6 * s * Math.sin(a - 2.5));
    ctx.closePath(); ctx.fill(); ctx.stroke();
    ctx.fillStyle = "#000"; ctx.font = "11px sans-serif";
    ctx.fillText(String(r.id), x + s, y - s);
    drawn.push(r.id);
  }
  // Publication -> drawn, for tiles stamped with UNIX time (outside the simulator): read by
  // the view's latency bench (view/benches/page.rs) as window.cairnLatency, seconds.
  const now = Date.now() / 1000;
  for (const s of view.drawnStamps) {
    window.cairnLatency.push(now - s);
    if (window.cairnLatency.length > 100000) window.cairnLatency.shift();
  }
  view.drawnStamps = [];
  view.frames++;
  stats.dataset.robotsDrawn = drawn.sort((a, b) => a - b).join(",");
  stats.dataset.assignmentLines = String(lines);
  stats.dataset.frames = String(view.frames);
}

function drawCoverage() {
  const c = document.getElementById("coverage-plot");
  const g = c.getContext("2d");
  g.fillStyle = "#15171a"; g.fillRect(0, 0, c.width, c.height);
  const pts = view.coverage;
  if (pts.length < 2) return;
  const useFraction = pts.some((p) => p.fraction != null);
  const val = (p) => useFraction ? (p.fraction || 0) : p.known_m2;
  const t0 = pts[0].t, t1 = pts[pts.length - 1].t;
  const vmax = useFraction ? 1 : Math.max(1e-9, ...pts.map(val));
  g.strokeStyle = "#7cf"; g.lineWidth = 1.5; g.beginPath();
  pts.forEach((p, i) => {
    const x = 4 + (c.width - 8) * (p.t - t0) / Math.max(1e-9, t1 - t0);
    const y = c.height - 4 - (c.height - 8) * val(p) / vmax;
    if (i) g.lineTo(x, y); else g.moveTo(x, y);
  });
  g.stroke();
  g.fillStyle = "#aaa"; g.font = "10px sans-serif";
  g.fillText(useFraction ? "coverage of reachable free space" : "known area (m²)", 6, 12);
  g.fillText(`${(t1 - t0).toFixed(0)} s`, c.width - 40, c.height - 6);
}

// ---- side panel ----------------------------------------------------------------------------

function refreshPanel() {
  const last = view.coverage[view.coverage.length - 1];
  const alive = [...view.robots.values()].filter((r) => r.alive).map((r) => r.id).sort((a, b) => a - b);
  stats.dataset.robotsAlive = alive.join(",");
  stats.dataset.tiles = String(view.tiles.size);
  stats.dataset.coveragePoints = String(view.coverage.length);
  stats.dataset.snapshots = String(view.snapshots);
  stats.dataset.updates = String(view.updates);
  if (last) {
    stats.dataset.knownM2 = last.known_m2.toFixed(2);
    stats.dataset.coverage = last.fraction == null ? "" : last.fraction.toFixed(4);
    document.getElementById("coverage-text").textContent =
      last.fraction == null ? "–" : (100 * last.fraction).toFixed(1) + " %";
    document.getElementById("known-text").textContent = last.known_m2.toFixed(1) + " m²";
  }
  document.getElementById("tiles-text").textContent = String(view.tiles.size);
  const a = view.assignment;
  if (a) {
    stats.dataset.round = String(a.round); stats.dataset.epoch = String(a.epoch);
    document.getElementById("assignment-text").textContent =
      `epoch ${a.epoch}, round ${a.round}: ${a.entries.length} assigned` +
      (a.unassigned.length ? `, ${a.unassigned.length} without target` : "") +
      (a.released.length ? `, released ${a.released.join(", ")}` : "");
  }
  const list = document.getElementById("robots");
  const ids = [...view.robots.keys()].sort((x, y) => x - y);
  if (list.children.length !== ids.length) list.textContent = "";
  ids.forEach((id, i) => {
    const r = view.robots.get(id);
    let li = list.children[i];
    if (!li) {
      li = document.createElement("li");
      li.addEventListener("click", () => select(Number(li.dataset.robot)));
      list.appendChild(li);
    }
    li.dataset.robot = String(id);
    li.dataset.alive = String(r.alive);
    li.dataset.phase = r.phase;
    li.className = id === view.selected ? "selected" : "";
    const html = `<span class="swatch" style="background:${colorOf(id)}"></span>robot ${id} · ${r.phase}`;
    if (li._html !== html) { li._html = html; li.innerHTML = html; }
  });
  const counters = document.getElementById("counters");
  counters.textContent = "";
  for (const [k, v] of Object.entries(view.counters)) {
    if (!k.startsWith("rejected") && !k.startsWith("dropped")) continue;
    const tr = counters.insertRow();
    tr.insertCell().textContent = k; tr.insertCell().textContent = String(v);
  }
  if (!counters.rows.length) counters.innerHTML = '<tr><td class="muted">no rejections, no drops</td></tr>';
  showSelected();
}

function select(id) { view.selected = id; view.dirty = true; refreshPanel(); }

function showSelected() {
  const box = document.getElementById("robot-status");
  const r = view.robots.get(view.selected);
  box.dataset.robot = r ? String(r.id) : "";
  if (!r) { box.innerHTML = '<span class="muted">none</span>'; return; }
  const p = poseOf(r);
  const goal = view.assignment && view.assignment.entries.find((e) => e.robot === r.id);
  const rows = [
    ["robot", r.id], ["alive", r.alive], ["phase", r.phase], ["mode", r.mode],
    ["pose", p ? `${p[0].toFixed(2)}, ${p[1].toFixed(2)}, ${(p[2] * 180 / Math.PI).toFixed(0)}°` : "–"],
    ["goal", r.goal ? `${r.goal[0].toFixed(2)}, ${r.goal[1].toFixed(2)}` : "–"],
    ["assigned", goal ? `target ${goal.target} at ${goal.viewpoint[0].toFixed(2)}, ${goal.viewpoint[1].toFixed(2)}` : "–"],
    ["localisation lost", r.localization_lost],
    ["bids", (view.bids.get(r.id) || []).length],
    ["last heard", `${r.last_heard.toFixed(1)} s`],
  ];
  for (const [k, v] of Object.entries(r.counters)) rows.push([k, Number.isInteger(v) ? v : v.toFixed(2)]);
  box.innerHTML = "<table>" + rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join("") + "</table>";
}

// ---- interaction ---------------------------------------------------------------------------

let drag = null;
canvas.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, moved: false }; });
window.addEventListener("mouseup", (e) => {
  if (drag && !drag.moved) pick(e);
  drag = null;
});
window.addEventListener("mousemove", (e) => {
  if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
  if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
  if (!drag.moved) return;
  view.cx -= dx / view.scale; view.cy += dy / view.scale;
  drag.x = e.clientX; drag.y = e.clientY;
  view.userMoved = true; view.dirty = true;
});
canvas.addEventListener("wheel", (e) => {
  e.preventDefault();
  const r = canvas.getBoundingClientRect();
  const [wx, wy] = toWorld(e.clientX - r.left, e.clientY - r.top);
  const k = Math.exp(-e.deltaY * 0.0015);
  view.scale = Math.min(2000, Math.max(0.01, view.scale * k));
  // Keep the point under the cursor where it is.
  const [nx, ny] = toWorld(e.clientX - r.left, e.clientY - r.top);
  view.cx += wx - nx; view.cy += wy - ny;
  view.userMoved = true; view.dirty = true;
}, { passive: false });
canvas.addEventListener("dblclick", () => { view.userMoved = false; view.dirty = true; });

function pick(e) {
  const r = canvas.getBoundingClientRect();
  const px = e.clientX - r.left, py = e.clientY - r.top;
  let best = null, bestD = 15;
  for (const robot of view.robots.values()) {
    const p = poseOf(robot);
    if (!p) continue;
    const [x, y] = toScreen(p[0], p[1]);
    const d = Math.hypot(x - px, y - py);
    if (d < bestD) { best = robot.id; bestD = d; }
  }
  if (best != null) select(best);
}

// ---- loop ----------------------------------------------------------------------------------

// Redraws only when something changed (or continuously with ?animate, to measure frame rates).
const animate = new URLSearchParams(location.search).has("animate");
function frame() {
  // The side panel at most once a frame, however many batches arrived.
  if (view.panelDirty) { view.panelDirty = false; refreshPanel(); }
  if (view.dirty || animate) { view.dirty = false; draw(); drawCoverage(); }
  requestAnimationFrame(frame);
}
window.addEventListener("resize", () => { view.dirty = true; });
connect();
requestAnimationFrame(frame);
