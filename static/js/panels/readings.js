// Drought on the map, what a hovered cell holds, the sensors' readings and CSV uploads.
import { api, say } from "../api.js";
import { sensorChart } from "../charts.js";
import { TERRAIN } from "../map.js";
import { $, ask, emit, on, state, when } from "../store.js";

let map;

async function loadDrought() {
  const wanted = ask("drought");
  const d = await api(`/fields/${state.field.id}/drought`);
  if (!wanted()) return;
  state.drought = d;
  map.setLayer("drought", d.drought);
}

export function showHover(cell) {
  if (!cell || !state.field) return;
  const [r, c] = cell;
  const terrain = TERRAIN[state.field.grid[r][c]]?.name ?? "?";
  const d = state.drought;
  let drought = "";
  if (d && d.basis[r][c] !== 0) {
    // The ants' index and the dose's estimate differ where the value is assumed: say which.
    const basis = d.basis_names[d.basis[r][c]];
    drought = `, drought ${d.drought[r][c].toFixed(2)} (${basis})`;
    if (d.basis[r][c] >= 3) drought += `, watered as ${d.estimate[r][c].toFixed(2)} (best estimate)`;
  }
  const b = state.balance, deficit = b?.drought[r]?.[c];
  if (deficit != null) drought += `, deficit ${deficit.toFixed(2)} \u00b1 ${b.sd[r][c].toFixed(2)} (water balance)`;
  const last = state.readings.find((x) => x.row === r && x.col === c);
  const reading = last ? `, last reading ${last.drought.toFixed(2)} (${last.sensor_id}, ${when(last.measured_at)})` : "";
  $("hover").textContent = `cell (${r}, ${c}): ${terrain}${drought}${reading}`;
}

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
      for (const v of [r.sensor_id, `(${r.row}, ${r.col})`, r.drought.toFixed(2), when(r.measured_at)]) {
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

async function uploadCsv(e) {
  e.preventDefault();
  say($("csv-error"));
  $("csv-state").textContent = "";
  const form = new FormData();
  form.append("file", $("csv-file").files[0]);
  try {
    const stored = await api(`/fields/${state.field.id}/readings/csv`, { method: "POST", form });
    $("csv-error").textContent = "";
    await Promise.all([loadReadings(), loadDrought(), emit("readings")]);
    $("csv-state").textContent = `Stored ${stored.stored} readings.`;
  } catch (err) {
    say($("csv-error"), err);
  }
}

export function init(mapView) {
  map = mapView;
  $("csv-form").addEventListener("submit", uploadCsv);
  on("field", () => Promise.all([loadDrought(), loadReadings()]));
  on("cruise", () => Promise.all([loadDrought(), loadReadings()]));
}
