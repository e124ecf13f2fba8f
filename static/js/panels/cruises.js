// The cruises recorded on a field, and how often each cell was watered.
import { api, listAll } from "../api.js";
import { $, ask, on, state, when } from "../store.js";

let map;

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
    li.textContent = `#${c.id} ${c.mode} ${c.status}, ended ${when(c.ended_at)}: ${c.path.length} cells, ${c.irrigated.length} sprayed, ${c.litres.toFixed(1)} L, ${c.readings_taken} readings`;
    list.append(li);
  }
  if (!cruises.length) list.innerHTML = "<li class=muted>No cruise recorded yet.</li>";
  map.setLayer("visits", visits);
  await loadWater();
}

/** The days chosen in the water report's range, as the API's query (local days). */
function range() {
  const f = $("water-range").elements, q = new URLSearchParams();
  if (f.since.value) q.set("since", new Date(`${f.since.value}T00:00`).toISOString());
  if (f.until.value) q.set("until", new Date(`${f.until.value}T23:59:59.999`).toISOString());
  return q.toString() ? `?${q}` : "";
}

/** Litres against what the farmer would have given without FieldAnt (daily ET replacement). */
function saving(water) {
  const days = `${water.farmer_days} day${water.farmer_days === 1 ? "" : "s"}`;
  if (water.water_saved === null) return `the farmer's daily ET replacement would have given none in these ${days} (rain covered the crop's use)`;
  const pct = Math.round(100 * Math.abs(water.water_saved));
  const than = `the farmer's daily ET replacement (${water.farmer_litres.toFixed(1)} L in ${days})`;
  return water.water_saved >= 0 ? `${pct} % less than ${than}` : `${pct} % more than ${than}`;
}

async function loadWater() {
  const wanted = ask("water");
  const query = range();
  const water = await api(`/fields/${state.field.id}/water${query}`);
  if (!wanted()) return;
  map.setLayer("given", water.litres_per_cell);
  const box = $("water-report");
  const n = water.cruises.length;
  box.textContent = n
    ? `Water given: ${water.total_litres.toFixed(1)} L in ${n} cruise${n === 1 ? "" : "s"}, ` +
      `${saving(water)}; ` +
      `${water.dry_cells_served} of ${water.dry_cells} dry crop cells reached (the "water given" layer shows where). `
    : query ? "No cruise ended in these days." : "";
  if (n) {
    const link = document.createElement("a");
    link.href = `/api/fields/${state.field.id}/water.csv${query}`;
    link.textContent = "Download the water report (CSV)";
    box.append(link);
  }
}

export function init(mapView) {
  map = mapView;
  on("field", loadCruises);
  on("cruise", loadCruises);
  $("water-range").addEventListener("submit", (e) => {
    e.preventDefault();
    if (state.field) loadWater().catch((err) => { $("water-report").textContent = err.message; });
  });
}
