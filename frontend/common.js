// LEGS frontend, shared by the console, the visitors' view and the replay: frames, map, chart.
"use strict";

// Same anchors as server/colormap.py: dark indigo -> violet -> orange -> pale yellow.
const ANCHORS = [[14, 12, 40], [84, 28, 120], [183, 55, 121], [251, 135, 97], [252, 253, 191]];
const COLOURS = { red: "#d22323", green: "#28aa3c", blue: "#2850d2", yellow: "#ebd228", orange: "#f08c1e",
  purple: "#8c3caa", pink: "#f082b4", brown: "#785028", white: "#f5f5f5", black: "#191919", grey: "#808080" };

function colour(v) {
  const x = Math.min(1, Math.max(0, v)) * (ANCHORS.length - 1);
  const lo = Math.min(ANCHORS.length - 2, Math.floor(x));
  const f = x - lo;
  const c = ANCHORS[lo].map((a, i) => Math.round(a * (1 - f) + ANCHORS[lo + 1][i] * f));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

function gradientCss() {
  return "linear-gradient(to right, " + ANCHORS.map((c) => `rgb(${c.join(",")})`).join(", ") + ")";
}

/** Quantised map (base64 uint8, value / max * 255) -> Float32Array of value / max in [0, 1]. */
function decodeLayer(text) {
  if (!text) return null;
  const raw = atob(text);
  const out = new Float32Array(raw.length);
  for (let i = 0; i < raw.length; i++) out[i] = raw.charCodeAt(i) / 255;
  return out;
}

// The CSRF value of the operator's login (from /api/login or /api/auth); sent with every mutation.
let csrf = null;
function setCsrf(value) { csrf = value || null; }

async function api(method, path, body) {
  const opts = { method, headers: {}, credentials: "same-origin" };
  if (method !== "GET" && csrf) opts.headers["X-CSRF-Token"] = csrf;
  if (body instanceof FormData) opts.body = body;
  else if (body !== undefined) { opts.body = JSON.stringify(body); opts.headers["Content-Type"] = "application/json"; }
  const res = await fetch(path, opts);
  const text = await res.text();
  let data = null;
  try { data = text ? JSON.parse(text) : null; } catch (e) { data = { detail: text }; }
  if (!res.ok) {
    const detail = data && data.detail ? (typeof data.detail === "string" ? data.detail : JSON.stringify(data.detail)) : res.statusText;
    throw new Error(`${res.status}: ${detail}`);
  }
  return data;
}

/** The 2D map: heatmap of a layer, obstacles, objects, robot with its fan, the pointing cone. */
class MapView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.scene = null;
    this.frame = null;
    this.layer = "belief";
    this.draft = null; // [x0, y0, x1, y1] metres while the operator drags a ray
  }
  setScene(scene) { this.scene = scene; this.draw(); }
  setFrame(frame) { this.frame = frame; this.draw(); }
  get cellPx() { return this.canvas.width / Math.max(this.scene.size[0], this.scene.size[1]); }
  /** Canvas pixel of a map point in metres (+y up on screen, as in the 3D view). */
  px(x, y) {
    const s = this.cellPx / this.scene.cell_size;
    return [x * s, this.canvas.height - y * s];
  }
  /** Map point in metres of a mouse event. */
  metres(ev) {
    const r = this.canvas.getBoundingClientRect();
    const s = this.cellPx / this.scene.cell_size;
    const cx = (ev.clientX - r.left) * (this.canvas.width / r.width);
    const cy = (ev.clientY - r.top) * (this.canvas.height / r.height);
    return [cx / s, (this.canvas.height - cy) / s];
  }
  draw() {
    const { ctx, canvas, scene, frame } = this;
    if (!scene) return;
    const [W, H] = scene.size;
    const c = this.cellPx;
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    const values = frame ? decodeLayer(this.layer === "belief" ? frame.belief : frame.layers[this.layer]) : null;
    const blocked = new Set(scene.obstacles.map(([x, y]) => y * W + x));
    for (let y = 0; y < H; y++) for (let x = 0; x < W; x++) {
      const i = y * W + x;
      ctx.fillStyle = blocked.has(i) ? "#3c3c42" : colour(values ? values[i] : 0);
      ctx.fillRect(x * c, canvas.height - (y + 1) * c, c + 0.5, c + 0.5);
    }
    ctx.strokeStyle = "rgba(255,255,255,0.08)";
    ctx.lineWidth = 1;
    for (let x = 0; x <= W; x++) { ctx.beginPath(); ctx.moveTo(x * c, 0); ctx.lineTo(x * c, canvas.height); ctx.stroke(); }
    for (let y = 0; y <= H; y++) { ctx.beginPath(); ctx.moveTo(0, y * c); ctx.lineTo(canvas.width, y * c); ctx.stroke(); }
    if (frame) this.drawFan(frame, W, H, c);
    this.drawObjects(frame, c);
    if (frame && frame.cone) this.drawCone(frame.cone);
    if (frame) this.drawRobot(frame, c);
    if (this.draft) this.drawRay(this.draft, "#ffd166", true);
  }
  drawFan(frame, W, H, c) {
    const { ctx, canvas } = this;
    ctx.strokeStyle = "rgba(110, 210, 255, 0.85)";
    ctx.lineWidth = 1.5;
    for (const i of frame.fan) {
      const x = i % W, y = Math.floor(i / W);
      ctx.strokeRect(x * c + 2, canvas.height - (y + 1) * c + 2, c - 4, c - 4);
    }
  }
  drawObjects(frame, c) {
    const { ctx, scene } = this;
    const target = frame && frame.target;
    ctx.font = `${Math.max(10, c * 0.22)}px DejaVu Sans, sans-serif`;
    ctx.textAlign = "center";
    for (const o of scene.objects) {
      const [px, py] = this.px((o.cell[0] + 0.5) * scene.cell_size, (o.cell[1] + 0.5) * scene.cell_size);
      if (o.id === target) {
        ctx.strokeStyle = "#ffc400"; ctx.lineWidth = 3;
        ctx.beginPath(); ctx.arc(px, py, c * 0.36, 0, 2 * Math.PI); ctx.stroke();
      }
      ctx.fillStyle = COLOURS[(o.attributes.color || o.attributes.colour || "").toLowerCase()] || "#9aa";
      ctx.strokeStyle = "#fff"; ctx.lineWidth = 1.5;
      ctx.beginPath(); ctx.arc(px, py, c * 0.2, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      // white with a dark outline: readable on the dark and on the pale yellow cells alike
      ctx.lineJoin = "round"; ctx.lineWidth = 3; ctx.strokeStyle = "rgba(14, 12, 40, 0.9)";
      ctx.strokeText(o.id, px, py + c * 0.45);
      ctx.fillStyle = "#fff";
      ctx.fillText(o.id, px, py + c * 0.45);
    }
  }
  drawRobot(frame, c) {
    const { ctx, scene } = this;
    const [x, y, h] = frame.pose;
    const [px, py] = this.px((x + 0.5) * scene.cell_size, (y + 0.5) * scene.cell_size);
    const a = -h * Math.PI / 2; // canvas y points down
    ctx.save(); ctx.translate(px, py); ctx.rotate(a);
    ctx.fillStyle = "#f5be1e"; ctx.strokeStyle = "#1d2433"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(c * 0.38, 0); ctx.lineTo(-c * 0.26, c * 0.26); ctx.lineTo(-c * 0.14, 0);
    ctx.lineTo(-c * 0.26, -c * 0.26); ctx.closePath(); ctx.fill(); ctx.stroke();
    ctx.restore();
  }
  drawCone(cone) {
    const span = Math.hypot(...this.scene.size) * this.scene.cell_size;
    const [ax, ay] = cone.axis;
    const n = Math.hypot(ax, ay) || 1;
    const end = [cone.apex[0] + ax / n * span, cone.apex[1] + ay / n * span];
    const half = cone.sigma_deg * Math.PI / 180; // one sigma_g, as in the 3D view
    const { ctx } = this;
    const [x0, y0] = this.px(cone.apex[0], cone.apex[1]);
    const dir = Math.atan2(-(end[1] - cone.apex[1]), end[0] - cone.apex[0]);
    const r = span * this.cellPx / this.scene.cell_size;
    ctx.fillStyle = "rgba(255, 140, 50, 0.18)";
    ctx.beginPath(); ctx.moveTo(x0, y0); ctx.arc(x0, y0, r, dir - half, dir + half); ctx.closePath(); ctx.fill();
    this.drawRay([cone.apex[0], cone.apex[1], end[0], end[1]], "#ff8c32", false);
    ctx.fillStyle = "#4682b4"; ctx.strokeStyle = "#fff"; ctx.lineWidth = 2;
    ctx.beginPath(); ctx.arc(x0, y0, this.cellPx * 0.18, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
  }
  drawRay([x0, y0, x1, y1], stroke, dashed) {
    const { ctx } = this;
    const a = this.px(x0, y0), b = this.px(x1, y1);
    ctx.strokeStyle = stroke; ctx.lineWidth = 3; ctx.setLineDash(dashed ? [8, 6] : []);
    ctx.beginPath(); ctx.moveTo(...a); ctx.lineTo(...b); ctx.stroke(); ctx.setLineDash([]);
  }
}

/** Entropy, max belief and target belief over the steps, on one small canvas. */
class Chart {
  constructor(canvas) { this.canvas = canvas; this.points = []; this.maxEntropy = 1; }
  /** Points from the session's history: [step, entropy, max belief, target belief or null]. */
  load(history) { this.points = (history || []).map(([step, h, m, t]) => ({ step, h, m, t })); this.draw(); }
  reset(maxEntropy) { this.points = []; this.maxEntropy = maxEntropy || 1; this.draw(); }
  add(frame) {
    const last = this.points[this.points.length - 1];
    const p = { step: frame.step, h: frame.entropy, m: frame.max_belief, t: frame.target_belief };
    if (last && last.step === p.step) this.points[this.points.length - 1] = p; else this.points.push(p);
    this.draw();
  }
  draw() {
    const cv = this.canvas, dpr = window.devicePixelRatio || 1;
    cv.width = cv.clientWidth * dpr; cv.height = cv.clientHeight * dpr;
    const ctx = cv.getContext("2d");
    ctx.scale(dpr, dpr);
    const w = cv.clientWidth, h = cv.clientHeight, pad = 26;
    ctx.clearRect(0, 0, w, h);
    ctx.strokeStyle = "#dde2ec"; ctx.lineWidth = 1; ctx.fillStyle = "#687189"; ctx.font = "11px DejaVu Sans, sans-serif";
    for (let k = 0; k <= 4; k++) {
      const y = pad / 2 + (h - pad) * k / 4;
      ctx.beginPath(); ctx.moveTo(pad, y); ctx.lineTo(w - 4, y); ctx.stroke();
      ctx.fillText((1 - k / 4).toFixed(2), 0, y + 4);
    }
    const n = this.points.length;
    if (!n) return;
    const x0 = this.points[0].step, x1 = Math.max(this.points[n - 1].step, x0 + 1);
    const X = (s) => pad + (w - pad - 6) * (s - x0) / (x1 - x0);
    const Y = (v) => pad / 2 + (h - pad) * (1 - v);
    const series = [["h", "#2859c5", (v) => v / this.maxEntropy], ["m", "#c5283d", (v) => v], ["t", "#d69a00", (v) => v]];
    for (const [key, stroke, f] of series) {
      if (this.points.every((p) => p[key] === undefined || p[key] === null)) continue;
      ctx.strokeStyle = stroke; ctx.lineWidth = 2; ctx.beginPath();
      this.points.forEach((p, i) => { const y = Y(f(p[key] || 0)); i ? ctx.lineTo(X(p.step), y) : ctx.moveTo(X(p.step), y); });
      ctx.stroke();
    }
    ctx.fillStyle = "#687189";
    ctx.fillText(`step ${x0}`, pad, h - 2);
    ctx.textAlign = "right"; ctx.fillText(`step ${x1}`, w - 4, h - 2); ctx.textAlign = "left";
  }
}

function setText(id, text) { const el = document.getElementById(id); if (el) el.textContent = text; }

/** The numbers under the 3D view. */
function showStats(frame) {
  setText("st-step", frame.step);
  setText("st-action", frame.action || "—");
  setText("st-entropy", frame.entropy.toFixed(2));
  setText("st-max", frame.max_belief.toFixed(3));
  setText("st-target", frame.target_belief == null ? "hidden" : frame.target_belief.toFixed(3));
  const found = frame.found;
  setText("st-found", found ? (found.object_id || `cell ${found.cell}`) + (found.success === null ? "" : found.success ? " ✔" : " ✘") : "—");
  const pill = document.getElementById("status-pill");
  if (pill) { pill.textContent = frame.status; pill.className = "pill " + frame.status; }
  const marks = frame.marks ? ` + Set-of-Marks (${frame.marks.grounder}${frame.marks.error ? ", failed" : ""})` : "";
  const said = frame.instructions && frame.instructions.length ? frame.instructions.map((t) => `“${t}”`).join(" + ")
    : frame.instruction ? `“${frame.instruction}”` : null;
  setText("instruction-shown", said ? `${said} · ${frame.grounder}${marks}` : "no instruction yet");
}

/** What FIND named, whether that was right (when the true target is shown), and what comes next. */
function resultText(frame, scene) {
  const found = frame.found;
  if (frame.status !== "done" || !found) return null;
  const label = found.label || (scene && scene.descriptions && scene.descriptions[found.object_id]);
  const what = found.object_id ? `${found.object_id}${label ? ` (${label})` : ""}` : `cell ${found.cell}, where no object stands`;
  const verdict = found.success === true ? "✔ right: that is the object meant."
    : found.success === false ? "✘ wrong: the object meant is elsewhere."
    : "Right or wrong is not shown while the true target is hidden.";
  return { text: `FIND: the robot names ${what}. ${verdict}`, kind: found.success === true ? "ok" : found.success === false ? "bad" : "unknown" };
}

/** The result banner: shown after FIND with `next` (what the person can do now), hidden otherwise. */
function showResult(frame, scene, next) {
  const el = document.getElementById("result");
  if (!el) return;
  const result = resultText(frame, scene);
  el.hidden = !result;
  if (!result) return;
  el.className = `result ${result.kind}`;
  el.replaceChildren(Object.assign(document.createElement("strong"), { textContent: result.text }),
    Object.assign(document.createElement("span"), { textContent: ` ${next}` }));
}

function showStreamState(up) {
  const p = document.getElementById("stream-pill");
  p.className = up ? "pill live" : "pill";
  p.textContent = up ? "live" : "reconnecting";
}

/** Open /ws/stream and hand every frame to `onFrame`; reconnects after a drop. */
function connectStream(onFrame, onState) {
  const url = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws/stream";
  const ws = new WebSocket(url);
  ws.onopen = () => onState && onState(true);
  ws.onmessage = (ev) => { const f = JSON.parse(ev.data); window.__legsFrames = (window.__legsFrames || 0) + 1; onFrame(f); };
  ws.onclose = () => { onState && onState(false); setTimeout(() => connectStream(onFrame, onState), 1000); };
}

/** Embed the viser 3D view (same host, its own port). */
async function embed3d(container) {
  const { viser_port } = await api("GET", "/api/view");
  if (!viser_port) {
    container.replaceChildren(Object.assign(document.createElement("div"), { className: "note", textContent: "3D view is off (legs serve --no-3d)" }));
    return;
  }
  const frame = document.createElement("iframe");
  frame.src = `${location.protocol}//${location.hostname}:${viser_port}/`;
  frame.title = "LEGS 3D belief view";
  frame.id = "view3d-frame";
  container.appendChild(frame);
}
