// The operator console: every control goes through the authenticated API.
"use strict";

const map = new MapView(document.getElementById("map"));
const chart = new Chart(document.getElementById("chart"));
let recording = null;
let operator = false;
let lastStatus = null;
const REFUSED = "This console's token was refused: the server now has another one (it restarted and made a new "
  + "token). Log in with the token it printed; start it with LEGS_TOKEN or --token-file to keep one across restarts.";
const SEARCHING = new Set(["run", "step"]); // buttons that would search on, by id
const MOVES = new Set(["turn_left", "forward", "turn_right", "look", "backward", "find"]); // by data-cmd

function say(text, isError) {
  const el = document.getElementById("status-line");
  el.textContent = text;
  el.className = "statusline " + (isError ? "err" : "okmsg");
}

async function call(method, path, body, done) {
  try {
    const data = await api(method, path, body);
    if (done) say(done);
    return data;
  } catch (err) {
    say(err.message, true);
    if (err.message.startsWith("401") || err.message.includes("CSRF")) {
      showLogin(true, err.message.includes("refused") ? REFUSED : null);
    }
    return null;
  }
}

/** Show the login card (and why, when a token was refused) and lock the controls, or the reverse. */
function showLogin(show, why) {
  operator = !show;
  document.getElementById("login-card").hidden = !show;
  const reason = document.getElementById("login-why");
  reason.hidden = !why;
  reason.textContent = why || "";
  if (show) setCsrf(null);
  updateControls();
}

/** Controls work for the operator only; after FIND, those that would search on are off until Reset. */
function updateControls() {
  const done = map.frame && map.frame.status === "done";
  document.querySelectorAll("aside button:not(#stop), aside input, aside select").forEach((el) => {
    if (el.closest("#login-card")) return;
    el.disabled = !operator || (done && (SEARCHING.has(el.id) || MOVES.has(el.dataset.cmd)));
  });
}

async function login(token) {
  const auth = await call("POST", "/api/login", { token }, "logged in as operator");
  if (auth) setCsrf(auth.csrf);
  showLogin(!auth);
  return auth;
}

function onFrame(frame) {
  if (frame.recording !== recording) { recording = frame.recording; chart.reset(maxEntropy()); refreshState(); }
  map.setFrame(frame);
  chart.add(frame);
  showStats(frame);
  const next = frame.status === "done" && document.getElementById("continuous").checked
    ? "A new search starts in a moment (keep searching after FIND is on)."
    : "Press ↺ Reset to search again.";
  showResult(frame, map.scene, next);
  if (frame.status !== lastStatus) onStatus(frame);
  if (frame.error) say(frame.error, true);
}

/** The status line follows the search: searching, paused, or what FIND named. */
function onStatus(frame) {
  lastStatus = frame.status;
  updateControls();
  if (frame.status === "done") say(`FIND after ${frame.step} step${frame.step === 1 ? "" : "s"}: the episode is over (the result is below)`);
  else if (frame.status === "running") say("searching…");
  else if (frame.status === "paused" && frame.step > 0) say(`paused at step ${frame.step}`);
}

function maxEntropy() {
  if (!map.scene) return 1;
  const [W, H] = map.scene.size;
  return Math.log(W * H - map.scene.obstacles.length);
}

async function refreshState() {
  const state = await call("GET", "/api/session");
  if (!state) return;
  map.setScene(state.scene);
  fillSelect("solver", state.solvers, state.settings.solver);
  fillSelect("belief", state.beliefs, state.settings.belief);
  for (const k of ["w_v", "w_g", "w_l"]) setSlider(k, state.config.fusion[k]);
  setSlider("num_sims", state.config.planner.num_sims);
  setSlider("interval", state.settings.step_interval_s);
  map.layer = state.settings.layer;
  document.querySelectorAll("#layer-tabs button").forEach((o) => o.classList.toggle("on", o.dataset.layer === map.layer));
  document.getElementById("reveal").checked = state.settings.reveal_target;
  document.getElementById("continuous").checked = state.settings.continuous;
  setText("robot-state", `${state.robot.kind}: ${state.robot.state}`);
  chart.maxEntropy = maxEntropy();
  chart.load(state.history);
  onFrameIfNew(state.frame);
  loadRecordings();
}

function onFrameIfNew(frame) { if (!map.frame || map.frame.step !== frame.step || frame.recording !== recording) onFrame(frame); }

function fillSelect(id, options, value) {
  document.getElementById(id).replaceChildren(...options.map((o) => new Option(o, o, o === value, o === value)));
}

function setSlider(id, value) {
  document.getElementById(id).value = value;
  document.getElementById("o_" + id).textContent = value;
}

function link(text, href) { return Object.assign(document.createElement("a"), { textContent: text, href }); }

/** One line per recording; every value goes in as text (a scene's name is the uploader's). */
async function loadRecordings() {
  const list = await api("GET", "/api/recordings").catch(() => []);
  const rows = list.slice(0, 20).map((r) => {
    const row = document.createElement("div");
    const status = r.status && r.status !== "done" ? ` · ${r.status}` : "";
    row.append(`#${r.id} ${r.scene} · ${r.steps} steps${status} · `, link("replay", `/replay/${r.id}`), " · ",
      link("JSON", `/api/recordings/${r.id}?download=true`));
    return row;
  });
  document.getElementById("recordings").replaceChildren(...(rows.length ? rows : ["no recordings yet"]));
  const scenes = await api("GET", "/api/scenes").catch(() => []);
  fillSelect("scene-select", scenes, map.scene && map.scene.name);
}

function wire() {
  document.getElementById("colorbar").style.background = gradientCss();
  document.getElementById("stop").onclick = () => call("POST", "/api/robot/stop", undefined, "STOPPED");
  document.getElementById("login-form").onsubmit = (ev) => { ev.preventDefault(); login(document.getElementById("token").value); };
  document.getElementById("instruction-form").onsubmit = (ev) => { ev.preventDefault(); instruct("replace"); };
  document.getElementById("add").onclick = () => instruct("add");
  for (const [id, action] of [["run", "start"], ["pause", "pause"], ["step", "step"], ["reset", "reset"]]) {
    // the status line then follows the frames (onStatus); a reset says so itself
    document.getElementById(id).onclick = () => call("POST", "/api/session/control", { action }, action === "reset" ? "new episode: ready to search" : undefined);
  }
  document.querySelectorAll("[data-cmd]").forEach((b) => {
    // FIND's result comes with its frame (onStatus): no "find ✓" may cover it
    b.onclick = () => call("POST", `/api/robot/${b.dataset.cmd}`, undefined, b.dataset.cmd === "find" ? undefined : `${b.dataset.cmd} ✓`);
  });
  document.querySelectorAll("#layer-tabs button").forEach((b) => {
    b.onclick = () => {
      document.querySelectorAll("#layer-tabs button").forEach((o) => o.classList.toggle("on", o === b));
      map.layer = b.dataset.layer; map.draw();
      if (operator) call("PATCH", "/api/session/settings", { layer: b.dataset.layer });
    };
  });
  document.getElementById("solver").onchange = (ev) => patch({ solver: ev.target.value });
  document.getElementById("belief").onchange = (ev) => patch({ belief: ev.target.value });
  for (const k of ["w_v", "w_g", "w_l"]) slider(k, (v) => patch({ weights: { [k]: v } }));
  slider("num_sims", (v) => patch({ planner: { num_sims: Math.round(v) } }));
  slider("interval", (v) => patch({ step_interval_s: v }));
  document.getElementById("reveal").onchange = (ev) => patch({ reveal_target: ev.target.checked }).then(refreshState);
  document.getElementById("continuous").onchange = (ev) => patch({ continuous: ev.target.checked });
  document.getElementById("scene-load").onclick = () =>
    call("POST", "/api/scene/builtin", { name: document.getElementById("scene-select").value }, "scene loaded").then(refreshState);
  document.getElementById("scene-upload").onclick = () => document.getElementById("scene-file").click();
  document.getElementById("scene-file").onchange = (ev) => upload("/api/scene", ev.target.files[0], "scene uploaded").then(refreshState);
  document.getElementById("gesture-upload").onclick = () => document.getElementById("gesture-file").click();
  document.getElementById("gesture-file").onchange = (ev) => uploadPhoto(ev.target.files[0]);
  wireRay();
  wireTalk();
  wireWebcam();
}

/** Send the typed instruction: "replace" the one in effect, or "add" it to it. */
async function instruct(mode) {
  const text = document.getElementById("instruction").value.trim();
  if (!text) return say("type an instruction first: it has no words", true);
  const g = await call("POST", "/api/instruction", { text, mode }, mode === "add" ? `instruction added: “${text}”` : `instruction: “${text}”`);
  if (g) showKappa(g);
}

function slider(id, send) {
  const el = document.getElementById(id);
  el.oninput = () => { document.getElementById("o_" + id).textContent = el.value; };
  el.onchange = () => send(parseFloat(el.value));
}

function patch(body) { return call("PATCH", "/api/session/settings", body, "settings changed"); }

function upload(path, file, done, fields = {}) {
  if (!file) return Promise.resolve(null);
  const form = new FormData();
  form.append("file", file, file.name || "upload");
  Object.entries(fields).forEach(([name, value]) => form.append(name, value));
  return call("POST", path, form, done);
}

/** A photo of a person pointing: placed by the camera pose the operator typed (else the robot's
 * camera), applied to the belief or, with "preview only", read and checked without changing it. */
function uploadPhoto(file) {
  const pose = document.getElementById("photo-pose").value.trim();
  const preview = document.getElementById("photo-preview").checked;
  const fields = { apply: preview ? "false" : "true", ...(pose ? { camera_pose: pose } : {}) };
  const done = preview ? "gesture read (preview: the belief is unchanged)" : "gesture read from the image";
  return upload("/api/gesture/image", file, done, fields);
}

/** kappa per scene object, then the Set-of-Marks marks that match the words (kappa at least
 * MATCHING_KAPPA_FRACTION of the best, at most MAX_MATCHING_MARKS: frame.js, the rule of the 3D
 * view's camera panel), or why there are none. */
function showKappa(g) {
  const pills = Object.entries(g.kappa).map(([id, k]) => [`${id} ${k.toFixed(2)}`, g.grounder]);
  if (g.marks) {
    const where = `Set-of-Marks (${g.marks.grounder})`;
    const onMap = g.marks.marks.filter((m) => m.cell >= 0).sort((a, b) => b.kappa - a.kappa);
    const best = onMap.length ? onMap[0].kappa : 0;
    onMap.filter((m) => best > 0 && m.kappa >= MATCHING_KAPPA_FRACTION * best).slice(0, MAX_MATCHING_MARKS)
      .forEach((m) => pills.push([`mark ${m.mark} · cell ${m.cell} ${m.kappa.toFixed(2)}`, `${where}, ${m.source}`]));
    if (g.marks.error) pills.push([`marks failed: ${g.marks.error}`, where]);
  }
  document.getElementById("kappa").replaceChildren(...pills.map(([text, title]) => {
    const pill = document.createElement("span");
    pill.textContent = text;
    pill.title = title;
    return pill;
  }));
}

function wireRay() {
  const canvas = map.canvas;
  canvas.addEventListener("pointerdown", (ev) => {
    if (!operator || !map.scene) return;
    const [x, y] = map.metres(ev);
    map.draft = [x, y, x, y];
    canvas.setPointerCapture(ev.pointerId);
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (!map.draft) return;
    const [x, y] = map.metres(ev);
    map.draft[2] = x; map.draft[3] = y; map.draw();
  });
  canvas.addEventListener("pointerup", async () => {
    const d = map.draft; map.draft = null;
    if (!d) return;
    if (Math.hypot(d[2] - d[0], d[3] - d[1]) < 0.05) { map.draw(); return say("drag further to draw a pointing ray", true); }
    await call("POST", "/api/gesture/ray", { origin: [d[0], d[1]], direction: [d[2] - d[0], d[3] - d[1]] }, "pointing ray added");
  });
}

function wireTalk() {
  const button = document.getElementById("talk");
  let recorder = null, chunks = [];
  const start = async () => {
    if (!operator) return;
    try {
      const stream = await navigator.mediaDevices.getUserMedia({ audio: true });
      recorder = new MediaRecorder(stream);
      chunks = [];
      recorder.ondataavailable = (e) => chunks.push(e.data);
      recorder.onstop = async () => {
        stream.getTracks().forEach((t) => t.stop());
        const blob = new Blob(chunks, { type: recorder.mimeType || "audio/webm" });
        const g = await upload("/api/speech", new File([blob], "speech.webm", { type: blob.type.split(";")[0] }), "speech understood");
        if (g) { document.getElementById("instruction").value = g.transcript; showKappa(g); }
      };
      recorder.start();
      button.classList.add("live"); button.textContent = "● Listening… release to send";
    } catch (err) { say(`microphone: ${err.message}`, true); }
  };
  const stop = () => {
    if (recorder && recorder.state === "recording") recorder.stop();
    button.classList.remove("live"); button.textContent = "● Hold to talk";
  };
  button.addEventListener("pointerdown", start);
  button.addEventListener("pointerup", stop);
  button.addEventListener("pointerleave", stop);
}

function wireWebcam() {
  const button = document.getElementById("webcam"), video = document.getElementById("cam");
  let stream = null;
  button.onclick = async () => {
    if (!stream) {
      try { stream = await navigator.mediaDevices.getUserMedia({ video: true }); }
      catch (err) { return say(`camera: ${err.message}`, true); }
      video.srcObject = stream; video.style.display = "block"; button.textContent = "◉ Snap & send";
      return;
    }
    const canvas = document.createElement("canvas");
    canvas.width = video.videoWidth; canvas.height = video.videoHeight;
    canvas.getContext("2d").drawImage(video, 0, 0);
    stream.getTracks().forEach((t) => t.stop()); stream = null;
    video.style.display = "none"; button.textContent = "◉ Webcam gesture";
    canvas.toBlob((blob) => upload("/api/gesture/image", new File([blob], "snapshot.png", { type: "image/png" }), "gesture read from the snapshot"), "image/png");
  };
}

async function boot() {
  wire();
  const params = new URLSearchParams(location.search);
  if (params.get("token")) {
    history.replaceState(null, "", location.pathname); // the token leaves the address bar at once
    await login(params.get("token"));
  } else {
    const auth = await api("GET", "/api/auth");
    setCsrf(auth.csrf);
    showLogin(!auth.operator, auth.token_refused ? REFUSED : null);
  }
  await refreshState();
  embed3d(document.getElementById("view3d"));
  connectStream(onFrame, showStreamState);
  setInterval(() => { if (operator) api("POST", "/api/robot/heartbeat").catch(() => {}); }, 1000);
}

boot();
