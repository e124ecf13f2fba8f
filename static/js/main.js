// The operator's dashboard: fields, readings, plans, results and the rover.
import { api, listAll, say, setToken, token } from "./api.js";
import { convergenceChart, sensorChart } from "./charts.js";
import { MapView, TERRAIN, terrainImage } from "./map.js";

const $ = (id) => document.getElementById(id);
/**
 * A ticket for an answer: `const wanted = ask("plans")` before a request, and after it
 * `if (!wanted()) return;`. A newer request of the same kind (another field selected,
 * another plan chosen) makes older answers stale, so they never paint over newer ones.
 */
const asked = {};
function ask(kind) {
  const n = (asked[kind] = (asked[kind] ?? 0) + 1);
  return () => asked[kind] === n;
}

const state = { field: null, plans: [], plan: null, round: 1, drought: null, readings: [], pickNext: "start", rover: {}, mission: null };

const map = new MapView($("map"), {
  onHover: (cell) => showHover(cell),
  onClick: (cell) => pickCell(cell),
});
window.fieldantMap = map; // for the browser tests: map.cellCenter(r, c)

// ---- token --------------------------------------------------------------------------
$("token").value = token();
$("token-state").textContent = token() ? "saved" : "";
$("token-form").addEventListener("submit", (e) => {
  e.preventDefault();
  setToken($("token").value);
  $("token-state").textContent = "saved";
});

// ---- fields -------------------------------------------------------------------------
async function loadFields(selectId) {
  const fields = await listAll("/fields");
  const list = $("field-list");
  list.textContent = "";
  for (const f of fields) {
    const li = document.createElement("li");
    const button = document.createElement("button");
    button.type = "button";
    button.textContent = `${f.name} (${f.rows}x${f.cols})`;
    button.addEventListener("click", () => selectField(f.id));
    li.append(button);
    li.dataset.id = f.id;
    list.append(li);
  }
  const id = selectId ?? state.field?.id ?? fields[0]?.id;
  if (id !== undefined) await selectField(id);
}

async function selectField(id) {
  say($("map-error"));
  const wanted = ask("field");
  try {
    const field = await api(`/fields/${id}`);
    if (!wanted()) return;
    state.field = field;
    for (const li of $("field-list").children) li.setAttribute("aria-current", String(Number(li.dataset.id) === id));
    $("field-title").textContent = `${field.name}: ${field.rows}x${field.cols} cells of ${field.cell_size} m`;
    $("delete-field").disabled = false;
    map.setField(field);
    await Promise.all([loadDrought(), loadReadings(), loadCruises(), loadPlans()]);
  } catch (err) {
    say($("map-error"), err);
  }
}

$("delete-field").addEventListener("click", async () => {
  const f = state.field;
  if (!f || !confirm(`Delete "${f.name}" with its readings, plans and cruise history?`)) return;
  try {
    await api(`/fields/${f.id}?confirm=true`, { method: "DELETE" });
    state.field = null;
    map.field = null;
    map.draw();
    $("field-title").textContent = "No field selected";
    $("delete-field").disabled = true;
    await loadFields(null);
  } catch (err) {
    say($("map-error"), err);
  }
});

$("upload-file").addEventListener("change", async () => {
  const file = $("upload-file").files[0];
  const box = $("upload-preview");
  box.textContent = "";
  say($("upload-error"));
  if (!file) return;
  if (file.type.startsWith("image/")) {
    const img = document.createElement("img");
    img.alt = "preview of the uploaded map";
    img.src = URL.createObjectURL(file);
    box.append(img);
    return;
  }
  const text = await file.text();
  let grid = null;
  try {
    const doc = JSON.parse(text);
    if (Array.isArray(doc.grid)) grid = doc.grid;
    else box.textContent = doc.type === "FeatureCollection" ? `GeoJSON with ${doc.features?.length ?? 0} features` : "";
  } catch {
    grid = text.split(/\r?\n/).filter((l) => l.length);
  }
  if (!grid || !grid.length) return;
  const bad = grid.findIndex((row) => [...row].some((ch) => !(ch in TERRAIN)));
  if (bad >= 0 || grid.some((row) => row.length !== grid[0].length)) {
    box.textContent = "The server will check this file: it does not look like a plain text map.";
    return;
  }
  const canvas = document.createElement("canvas");
  canvas.width = grid[0].length;
  canvas.height = grid.length;
  canvas.getContext("2d").putImageData(terrainImage(grid), 0, 0);
  canvas.style.width = "100%";
  box.append(canvas, document.createTextNode(`${grid.length} x ${grid[0].length} cells`));
});

$("upload-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  say($("upload-error"));
  const form = new FormData(e.target);
  try {
    const field = await api("/fields/upload", { method: "POST", form });
    await loadFields(field.id);
  } catch (err) {
    say($("upload-error"), err);
  }
});

// ---- map layers ---------------------------------------------------------------------
for (const name of ["drought", "visits", "sensors", "water"]) {
  $(`layer-${name}`).addEventListener("change", (e) => {
    map.show[name] = e.target.checked;
    map.draw();
  });
}
$("zoom-in").addEventListener("click", () => map.zoom(1.25));
$("zoom-out").addEventListener("click", () => map.zoom(0.8));
$("zoom-fit").addEventListener("click", () => map.fit());

async function loadDrought() {
  const wanted = ask("drought");
  const d = await api(`/fields/${state.field.id}/drought`);
  if (!wanted()) return;
  state.drought = d.drought;
  map.setLayer("drought", d.drought);
}

function showHover(cell) {
  if (!cell || !state.field) return;
  const [r, c] = cell;
  const terrain = TERRAIN[state.field.grid[r][c]]?.name ?? "?";
  const drought = state.drought ? state.drought[r][c].toFixed(2) : "-";
  const last = state.readings.find((x) => x.row === r && x.col === c);
  const reading = last ? `, last reading ${last.drought.toFixed(2)} (${last.sensor_id}, ${last.measured_at.slice(0, 16)})` : "";
  $("hover").textContent = `cell (${r}, ${c}): ${terrain}, drought ${drought}${reading}`;
}

function pickCell([r, c]) {
  const form = $("plan-form");
  form.elements[state.pickNext].value = `${r},${c}`;
  map.marks[state.pickNext] = [r, c];
  state.pickNext = state.pickNext === "start" ? "target" : "start";
  map.draw();
}

// ---- readings -----------------------------------------------------------------------
async function loadReadings() {
  // Probe readings for the map and the chart (a cruise's rover readings, one per cell,
  // would crowd them out), and the newest reading of every sensor from the server.
  const wanted = ask("readings");
  const [readings, latestPage] = await Promise.all([
    api(`/fields/${state.field.id}/readings?source=probe&limit=1000`),
    api(`/fields/${state.field.id}/readings/latest?limit=1000`),
  ]);
  if (!wanted()) return;
  state.readings = readings.items;
  map.layers.sensors = readings.items;
  const latest = latestPage.items;
  const table = $("latest-readings");
  table.textContent = "";
  if (latest.length) {
    table.insertAdjacentHTML("beforeend", "<tr><th>sensor</th><th>cell</th><th>drought</th><th>time</th></tr>");
    for (const r of latest) {
      const tr = document.createElement("tr");
      for (const v of [r.sensor_id, `(${r.row}, ${r.col})`, r.drought.toFixed(2), r.measured_at.slice(0, 16).replace("T", " ")]) {
        const td = document.createElement("td");
        td.textContent = v;
        tr.append(td);
      }
      table.append(tr);
    }
    sensorChart($("sensor-plot"), readings.items);
  } else {
    $("sensor-plot").textContent = "No readings yet.";
  }
}

$("csv-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  say($("csv-error"));
  const form = new FormData();
  form.append("file", $("csv-file").files[0]);
  try {
    const stored = await api(`/fields/${state.field.id}/readings/csv`, { method: "POST", form });
    $("csv-error").textContent = "";
    await Promise.all([loadReadings(), loadDrought()]);
    $("hover").textContent = `Stored ${stored.stored} readings.`;
  } catch (err) {
    say($("csv-error"), err);
  }
});

// ---- planning -----------------------------------------------------------------------
function cellOf(text, what) {
  const m = /^\s*(\d+)\s*,\s*(\d+)\s*$/.exec(text);
  if (!m) throw new Error(`${what}: write the cell as row,col (for example 0,2), or click the map.`);
  return [Number(m[1]), Number(m[2])];
}

$("plan-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  say($("plan-error"));
  const f = e.target.elements;
  try {
    if (!state.field) throw new Error("Select or upload a field first.");
    const body = {
      start: cellOf(f.start.value, "Start"), target: cellOf(f.target.value, "Target"),
      rounds: Number(f.rounds.value), algorithm: f.algorithm.value,
      colony: { ants: Number(f.ants.value), iterations: Number(f.iterations.value), alpha: Number(f.alpha.value),
                beta: Number(f.beta.value), rho: Number(f.rho.value), q0: Number(f.q0.value) },
    };
    if (f.seed.value) body.seed = Number(f.seed.value);
    const plan = await api(`/fields/${state.field.id}/plans`, { method: "POST", json: body });
    watchJob(plan);
  } catch (err) {
    say($("plan-error"), err);
  }
});

function watchJob(plan) {
  const job = plan.job;
  const bar = $("job-progress"), label = $("job-state"), cancel = $("cancel-job");
  cancel.disabled = false;
  cancel.onclick = async () => {
    try { await api(`/jobs/${job.id}/cancel`, { method: "POST" }); } catch (err) { say($("plan-error"), err); }
  };
  const source = new EventSource(`/api/jobs/${job.id}/events`);
  const show = (j) => {
    bar.max = j.total || 1;
    bar.value = j.done;
    const best = j.best_length ? `, best length ${j.best_length.toFixed(1)} cells` : "";
    label.textContent = `${j.state}: iteration ${j.done} of ${j.total}${best}`;
  };
  source.addEventListener("progress", (e) => show(JSON.parse(e.data)));
  source.addEventListener("end", async (e) => {
    source.close();
    cancel.disabled = true;
    const j = JSON.parse(e.data);
    show(j);
    if (j.state === "failed") say($("plan-error"), new Error(`Planning failed: ${j.error}`));
    await loadPlans(plan.id);
  });
  source.onerror = () => {
    if (source.readyState === EventSource.CLOSED) label.textContent += " (progress stream closed)";
  };
}

// ---- results ------------------------------------------------------------------------
async function loadPlans(selectId) {
  const wanted = ask("plans");
  const plans = await listAll(`/fields/${state.field.id}/plans`);
  if (!wanted()) return;
  state.plans = plans;
  const select = $("plan-select");
  select.textContent = "";
  for (const p of plans) {
    const option = new Option(`#${p.id} ${p.algorithm}, ${p.rounds} round(s), ${p.status}`, p.id);
    select.append(option);
  }
  const done = plans.filter((p) => p.status === "done");
  const id = selectId ?? done.at(-1)?.id;
  if (id !== undefined) {
    select.value = String(id);
    await showPlan(id);
  } else {
    state.plan = null;
    map.layers.routes = [];
    map.setLayer("water", null);
    for (const id of ["metrics", "convergence", "downloads", "round-select"]) $(id).textContent = "";
    $("metrics").textContent = "No finished plan for this field yet.";
    $("upload-mission").disabled = true;
  }
  compare(done);
}

$("plan-select").addEventListener("change", (e) => showPlan(Number(e.target.value)));
$("round-select").addEventListener("change", (e) => { state.round = Number(e.target.value); showRound(); });

async function showPlan(id) {
  const wanted = ask("plan");
  const plan = await api(`/plans/${id}`);
  if (!wanted() || plan.field_id !== state.field?.id) return;
  state.plan = plan;
  const select = $("round-select");
  select.textContent = "";
  for (let k = 1; k <= (plan.results?.length ?? 0); k++) select.append(new Option(`round ${k}`, k));
  state.round = 1;
  map.marks.start = plan.start;
  map.marks.target = plan.target;
  showRound();
}

function showRound() {
  const plan = state.plan;
  const results = plan?.results;
  $("upload-mission").disabled = !results || Boolean(state.rover?.recording);
  if (!results) {
    $("metrics").textContent = plan ? `Plan #${plan.id} is ${plan.status}.` : "";
    return;
  }
  const r = results[state.round - 1];
  map.layers.routes = [r.path, ...results.filter((_, k) => k !== state.round - 1).map((x) => x.path)];
  const water = state.field.grid.map((row) => new Array(row.length).fill(0));
  for (const s of r.irrigation) water[s.row][s.col] += s.litres;
  map.setLayer("water", water);
  const rows = [
    ["length", `${r.length_m.toFixed(1)} m (${r.length.toFixed(1)} cells)`],
    ["optimal", `${r.optimal_length_m.toFixed(1)} m`], ["ratio to optimal", r.ratio.toFixed(3)],
    ["coverage this round", `${(100 * r.coverage).toFixed(1)} %`],
    ["coverage in total", `${(100 * r.total_coverage).toFixed(1)} %`],
    ["litres", r.litres.toFixed(1)], ["water saved", `${(100 * r.water_saved).toFixed(1)} %`],
    ["refills", r.refills], ["iterations to converge", r.iterations_to_converge],
  ];
  const table = $("metrics");
  table.textContent = "";
  for (const [k, v] of rows) {
    const tr = table.insertRow();
    tr.insertCell().textContent = k;
    tr.insertCell().textContent = v;
  }
  convergenceChart($("convergence"), r.convergence);
  const base = `/api/plans/${plan.id}/rounds/${state.round}/export?format=`;
  $("downloads").innerHTML = "";
  for (const [fmt, label] of [["plan", "QGroundControl .plan"], ["waypoints", ".waypoints"], ["geojson", "GeoJSON"], ["kml", "KML"]]) {
    const a = document.createElement("a");
    a.href = base + fmt;
    a.textContent = label;
    a.setAttribute("download", "");
    $("downloads").append(a);
  }
}

function compare(done) {
  const box = $("compare");
  const last = (alg) => done.filter((p) => p.algorithm === alg).at(-1);
  const bayes = last("bayes"), classic = last("classic");
  box.textContent = "";
  if (!bayes || !classic) return;
  Promise.all([api(`/plans/${bayes.id}`), api(`/plans/${classic.id}`)]).then(([b, c]) => {
    const rounds = Math.min(b.results.length, c.results.length);
    const table = document.createElement("table");
    table.insertAdjacentHTML("beforeend", "<caption>Bayesian vs classic (same field)</caption><tr><th>round</th><th>length B / C</th><th>total coverage B / C</th></tr>");
    for (let k = 0; k < rounds; k++) {
      const tr = table.insertRow();
      tr.insertCell().textContent = k + 1;
      tr.insertCell().textContent = `${b.results[k].length.toFixed(1)} / ${c.results[k].length.toFixed(1)}`;
      tr.insertCell().textContent = `${(100 * b.results[k].total_coverage).toFixed(1)} % / ${(100 * c.results[k].total_coverage).toFixed(1)} %`;
    }
    box.append(table);
  }).catch((err) => { box.textContent = err.message; });
}

// ---- cruises ------------------------------------------------------------------------
async function loadCruises() {
  const wanted = ask("cruises");
  const cruises = await listAll(`/fields/${state.field.id}/cruises`);
  if (!wanted()) return;
  const list = $("cruise-list");
  list.textContent = "";
  const visits = state.field.grid.map((row) => new Array(row.length).fill(0));
  for (const c of cruises) {
    for (const [r, col] of c.irrigated) visits[r][col] += 1;
    const li = document.createElement("li");
    li.textContent = `#${c.id} ${c.mode} ${c.status}: ${c.path.length} cells, ${c.irrigated.length} sprayed, ${c.litres.toFixed(1)} L, ${c.readings_taken} readings`;
    list.append(li);
  }
  if (!cruises.length) list.innerHTML = "<li class=muted>No cruise recorded yet.</li>";
  map.setLayer("visits", visits);
}

// ---- rover --------------------------------------------------------------------------
function toGrid(lat, lon) {
  const f = state.field;
  const rad = Math.PI / 180;
  const east = (lon - f.lon) * Math.cos(f.lat * rad) * 111320;
  const north = (lat - f.lat) * 110574;
  const t = f.rotation * rad;
  const ge = east * Math.cos(t) - north * Math.sin(t);
  const gn = east * Math.sin(t) + north * Math.cos(t);
  return { row: -gn / f.cell_size, col: ge / f.cell_size };
}

function showRover(s) {
  state.rover = s;
  const dl = $("rover-state");
  const items = [
    ["link", s.connected ? `connected (${s.url})` : `not connected${s.error ? `: ${s.error}` : s.url ? ` (${s.url})` : ""}`],
    ["position", s.lat != null ? `${s.lat.toFixed(6)}, ${s.lon.toFixed(6)}` : "-"],
    ["heading", s.heading != null ? `${Math.round(s.heading)} deg` : "-"],
    ["armed", s.armed ? "yes" : "no"], ["mode", s.mode ?? "-"],
    ["battery", s.battery != null ? `${Math.round(s.battery)} %` : "-"],
    ["pump", s.pump == null ? "-" : s.pump > 0 ? `on (${Math.round(100 * s.pump)} %)` : "off"],
    ["mission", missionText(s)],
  ];
  if (s.lost_for_s) items.push(["lost for", `${Math.round(s.lost_for_s)} s`]);
  dl.textContent = "";
  for (const [k, v] of items) {
    dl.append(Object.assign(document.createElement("dt"), { textContent: k }),
              Object.assign(document.createElement("dd"), { textContent: v }));
  }
  if (state.field && s.lat != null) {
    map.layers.rover = { ...toGrid(s.lat, s.lon), heading: s.heading };
    map.draw();
  }
  $("mission-progress").max = s.parts || 1;
  $("mission-progress").value = s.recording ? (s.part || 0) : 0;
  // The mission as the server has it: a fresh page (another tab, a tablet) learns it here.
  if (s.mission_id && (!state.mission || state.mission.id !== s.mission_id)) {
    refreshMission(s.mission_id).catch(() => {});
  }
  const running = s.recording || (state.mission && state.mission.state === "running");
  $("start-mission").disabled = !(state.mission && state.mission.state === "uploaded" && s.connected);
  $("stop-mission").disabled = !running;
  // One mission at a time: the server refuses an upload while one runs.
  $("upload-mission").disabled = running || !state.plan?.results;
  if (state.wasRecording && !s.recording && state.mission) awaitEnd(state.mission.id);
  state.wasRecording = s.recording;
}

function missionText(s) {
  if (!s.mission_id) return "none";
  const part = s.parts ? `, part ${s.part ?? 0} of ${s.parts}` : "";
  const hold = s.holding ? `, ${s.holding === "refill" ? "refilling" : "spraying standing"} ${Math.round(s.hold_left_s ?? 0)} s` : "";
  return `#${s.mission_id}${s.recording ? " driving" : " uploaded"}${part}${hold}`;
}

async function refreshMission(id) {
  state.mission = await api(`/missions/${id ?? state.mission.id}`);
  const m = state.mission;
  const why = m.reason ? ` (${m.reason})` : "";
  $("mission-state").textContent = `Mission #${m.id}: ${m.state}${why}`;
  return m;
}

async function awaitEnd(id) {
  // The cruise is written when the vehicle says the mission ended: show it once it is.
  for (let k = 0; k < 40; k++) {
    const m = await refreshMission(id);
    if (m.state !== "running") break;
    await new Promise((r) => setTimeout(r, 250));
  }
  if (state.field) { loadCruises(); loadReadings(); loadDrought(); }
  showRover(state.rover);
}

async function watchRover() {
  const first = await api("/rover");
  showRover(first);
  if (!first.url) return; // no rover link configured on this server
  const source = new EventSource("/api/rover/events");
  source.addEventListener("state", (e) => showRover(JSON.parse(e.data)));
  source.onerror = () => {
    source.close();
    api("/rover").then(showRover).catch(() => {});
  };
}

$("upload-mission").addEventListener("click", async () => {
  say($("rover-error"));
  const plan = state.plan;
  try {
    const p = await api(`/plans/${plan.id}/rounds/${state.round}/mission/preview`);
    const minutes = Math.max(1, Math.round(p.seconds / 60));
    $("confirm-text").textContent = `Plan #${plan.id}, round ${state.round}: ${p.waypoints} waypoints (${p.count} mission items, ${p.stops} stops), ${p.distance_m.toFixed(0)} m, about ${minutes} min, ${p.litres.toFixed(1)} litres.`;
    const dialog = $("confirm-upload");
    dialog.returnValue = "";
    dialog.showModal();
    dialog.addEventListener("close", async () => {
      if (dialog.returnValue !== "ok") return;
      $("mission-state").textContent = "Uploading...";
      try {
        const m = await api(`/plans/${plan.id}/rounds/${state.round}/mission`, { method: "POST" });
        state.mission = m;
        $("mission-state").textContent = `Mission #${m.id} uploaded: ${m.count} items, read back and verified (checksum ${m.checksum}, ${(1000 * m.upload_seconds).toFixed(0)} ms).`;
        showRover(await api("/rover"));
      } catch (err) {
        $("mission-state").textContent = "";
        say($("rover-error"), err);
      }
    }, { once: true });
  } catch (err) {
    say($("rover-error"), err);
  }
});

$("start-mission").addEventListener("click", async () => {
  say($("rover-error"));
  try {
    state.mission = await api(`/missions/${state.mission.id}/start`, { method: "POST" });
    $("mission-state").textContent = `Mission #${state.mission.id}: ${state.mission.state}`;
  } catch (err) {
    say($("rover-error"), err);
  }
});

$("stop-mission").addEventListener("click", async () => {
  say($("rover-error"));
  try {
    const id = (state.mission && state.mission.id) || state.rover.mission_id;
    const m = await api(`/missions/${id}/stop`, { method: "POST" });
    state.mission = m;
    $("mission-state").textContent = `Mission #${m.id} stopped (${m.stop_method}).`;
    if (state.field) { loadCruises(); loadReadings(); loadDrought(); }
  } catch (err) {
    say($("rover-error"), err);
  }
});

// ---- start --------------------------------------------------------------------------
loadFields().catch((err) => say($("map-error"), err));
watchRover().catch((err) => say($("rover-error"), err));
