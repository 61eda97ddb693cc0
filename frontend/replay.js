// Replay of a recording: the frames it stored, in the console's map, with a step slider.
"use strict";

const map = new MapView(document.getElementById("map"));
const chart = new Chart(document.getElementById("chart"));
const slider = document.getElementById("slider");
let frames = [];
let timer = null;
let interrupted = false; // the server stopped before the episode ended: its last frame is not a result

function show(i) {
  const f = frames[i];
  if (!f) return;
  map.setFrame(f);
  showStats(f);
  showResult(f, map.scene, "");
  if (interrupted && i === frames.length - 1) {
    const pill = document.getElementById("status-pill");
    pill.textContent = "interrupted"; pill.className = "pill interrupted";
  }
  slider.value = i;
  setText("pos", `${i + 1} / ${frames.length}`);
  chart.points = frames.slice(0, i + 1).map((p) => ({ step: p.step, h: p.entropy, m: p.max_belief, t: p.target_belief }));
  chart.draw();
}

async function boot() {
  const id = location.pathname.split("/").pop();
  document.getElementById("colorbar").style.background = gradientCss();
  document.getElementById("export").href = `/api/recordings/${id}?download=true`;
  let rec;
  try { rec = await api("GET", `/api/recordings/${id}`); }
  catch (err) { setText("status-line", err.message); return; }
  setText("title", `replay of recording #${id} · ${rec.scene.name} · ${rec.robot}`);
  // The true target comes only to the operator or while it is revealed (server/routers/recordings.py).
  const target = rec.scene.target;
  frames = rec.events.filter((e) => e.kind === "frame").map((e) => e.payload);
  if (target) {
    const obj = rec.scene.objects.find((o) => o.id === target);
    const cell = obj.cell[1] * rec.scene.size[0] + obj.cell[0];
    frames.forEach((f) => {
      f.target = target; f.target_belief = decodeLayer(f.belief)[cell] * f.belief_peak;
      if (f.found && f.found.success == null) f.found.success = f.found.cell === cell;
    });
  }
  map.setScene(rec.scene);
  chart.maxEntropy = Math.log(rec.scene.size[0] * rec.scene.size[1] - rec.scene.obstacles.length);
  slider.max = Math.max(0, frames.length - 1);
  slider.oninput = () => show(parseInt(slider.value, 10));
  document.getElementById("play").onclick = () => {
    if (timer) { clearInterval(timer); timer = null; return; }
    timer = setInterval(() => { const i = parseInt(slider.value, 10) + 1; if (i >= frames.length) { clearInterval(timer); timer = null; } else show(i); }, 250);
  };
  document.querySelectorAll("#layer-tabs button").forEach((b) => {
    b.onclick = () => { document.querySelectorAll("#layer-tabs button").forEach((o) => o.classList.toggle("on", o === b)); map.layer = b.dataset.layer; map.draw(); };
  });
  document.getElementById("inputs").replaceChildren(...rec.events.filter((e) => e.kind === "input" || e.kind === "control")
    .map((e) => Object.assign(document.createElement("div"), { textContent: `step ${e.step} · ${e.kind}: ${JSON.stringify(e.payload).slice(0, 160)}` })));
  interrupted = rec.status === "interrupted";
  setText("status-line", `${frames.length} frames${interrupted ? " · interrupted: the server stopped before this episode ended" : ""}`);
  show(frames.length - 1);
}

boot();
