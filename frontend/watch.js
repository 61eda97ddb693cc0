// The visitors' page: the live search, read-only (no token, no hidden target unless revealed).
"use strict";

const map = new MapView(document.getElementById("map"));
const chart = new Chart(document.getElementById("chart"));
let recording = null;

async function scene() {
  const s = await api("GET", "/api/session");
  map.setScene(s.scene);
  const [W, H] = s.scene.size;
  chart.reset(Math.log(W * H - s.scene.obstacles.length));
  chart.load(s.history);
}

function onFrame(f) {
  if (f.recording !== recording) { recording = f.recording; scene(); }
  map.layer = f.layer; map.setFrame(f); chart.add(f); showStats(f);
  showResult(f, map.scene, "The next search starts when the operator resets the robot.");
}

document.getElementById("colorbar").style.background = gradientCss();
scene().then(() => connectStream(onFrame, showStreamState));
embed3d(document.getElementById("view3d"));
