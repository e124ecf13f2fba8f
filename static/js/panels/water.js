// The water balance: each cell's deficit this morning (a map layer), today's irrigation
// before the rover sets off (what it will water, what it cannot and why), and the weather
// the balance runs on (a station's CSV).
import { api, say } from "../api.js";
import { $, ask, driveText, on, state, when } from "../store.js";

let map;

/** The "today" layer's codes: watered, needy but out of reach, needy but out of time. */
export const TODAY = { watered: 1, unreachable: 2, late: 3 };

async function loadBalance() {
  const wanted = ask("balance");
  const b = await api(`/fields/${state.field.id}/balance`);
  if (!wanted()) return;
  state.balance = b;
  // On the crop only: a road's or a headland's deficit is no one's concern.
  const crop = state.field.grid;
  map.setLayer("balance", b.drought.map((row, r) => row.map((v, c) => (crop[r][c] === "c" ? v ?? 0 : 0))));
  const since = !b.since ? "no readings, cruises or weather yet"
    : b.days ? `replayed over ${b.days} days from ${b.since}` : "from today's readings";
  $("balance-summary").textContent =
    `This morning: ${b.stressed} of ${b.crop_cells} crop cells past the stress point ` +
    `(deficit above ${b.stress_p.toFixed(2)} of ${b.taw_mm.toFixed(0)} mm available water); ` +
    `crop water use about ${b.et0_mm.toFixed(1)} mm a day; ${since}.`;
}

async function loadWeather() {
  const wanted = ask("weather");
  const days = await api(`/fields/${state.field.id}/weather`);
  if (!wanted()) return;
  const table = $("weather-days");
  table.textContent = "";
  if (!days.length) return;
  table.insertAdjacentHTML("beforeend", "<tr><th>day</th><th>ET0 mm</th><th>rain mm</th><th>ET0 from</th></tr>");
  for (const d of days.slice(-7)) {
    const tr = document.createElement("tr");
    for (const v of [d.day, d.et0_mm.toFixed(1), d.rain_mm.toFixed(1), d.et0_source]) {
      tr.append(Object.assign(document.createElement("td"), { textContent: v }));
    }
    table.append(tr);
  }
}

function todayLayer(day) {
  const grid = state.field.grid.map((row) => Array.from(row, () => 0));
  for (const w of day.watered) grid[w.cell[0]][w.cell[1]] = TODAY.watered;
  for (const [r, c] of day.out_of_reach) grid[r][c] = TODAY.unreachable;
  for (const [r, c] of day.out_of_time) grid[r][c] = TODAY.late;
  return grid;
}

async function preview(e) {
  e.preventDefault();
  say($("day-error"));
  $("day-summary").textContent = "Planning today's irrigation...";
  const f = e.target.elements;
  try {
    if (!state.field) throw new Error("Select or upload a field first.");
    const wanted = ask("day");
    const body = { working_minutes: Number(f.working_minutes.value) };
    const day = await api(`/fields/${state.field.id}/irrigation-day`, { method: "POST", json: body });
    if (!wanted()) return;
    map.setLayer("today", todayLayer(day));
    const metres = day.cruises.reduce((sum, c) => sum + c.metres, 0);
    const left = [];
    if (day.out_of_reach.length) left.push(`${day.out_of_reach.length} out of reach (no drivable way from the rover)`);
    if (day.out_of_time.length) left.push(`${day.out_of_time.length} left for lack of working time`);
    $("day-summary").textContent = day.needy
      ? `${day.needy} crop cells need water before the next irrigation day. ` +
        `${day.watered.length} watered in ${day.cruises.length} cruises from (${day.start.join(", ")}): ` +
        `${driveText(metres, day.seconds, day.litres)}. ` +
        (left.length ? `Not today: ${left.join("; ")}.` : "Nothing needy is left out.")
      : "No crop cell needs water before the next irrigation day.";
  } catch (err) {
    $("day-summary").textContent = "";
    say($("day-error"), err);
  }
}

async function uploadWeather(e) {
  e.preventDefault();
  say($("weather-error"));
  $("weather-state").textContent = "";
  const form = new FormData();
  form.append("file", $("weather-file").files[0]);
  try {
    const stored = await api(`/fields/${state.field.id}/weather/csv`, { method: "POST", form });
    $("weather-state").textContent = `Stored ${stored.stored} days of weather.`;
    await Promise.all([loadWeather(), loadBalance()]);
  } catch (err) {
    say($("weather-error"), err);
  }
}

function showSchedule(s) {
  const f = $("schedule-form").elements;
  if (!s) {
    $("schedule-state").textContent = "No daily irrigation: the rover waters only when asked.";
    f.timezone.value = Intl.DateTimeFormat().resolvedOptions().timeZone || "UTC";
    return;
  }
  f.at.value = s.at.slice(0, 5);
  f.timezone.value = s.timezone;
  f.enabled.checked = s.enabled;
  const next = s.enabled ? `Next irrigation day ${when(s.next_run_at)}` : "Daily irrigation is off";
  $("schedule-state").textContent = `${next}.` + (s.last_outcome ? ` Last: ${s.last_outcome}.` : "");
}

async function loadSchedule() {
  const wanted = ask("schedule");
  const s = await api(`/fields/${state.field.id}/schedule`);
  if (wanted()) showSchedule(s.at ? s : null);
}

async function saveSchedule(e) {
  e.preventDefault();
  say($("schedule-error"));
  const f = e.target.elements;
  try {
    if (!state.field) throw new Error("Select or upload a field first.");
    const body = { at: f.at.value, timezone: f.timezone.value.trim(), enabled: f.enabled.checked };
    showSchedule(await api(`/fields/${state.field.id}/schedule`, { method: "PUT", json: body }));
  } catch (err) {
    say($("schedule-error"), err);
  }
}

export function init(mapView) {
  map = mapView;
  $("day-form").addEventListener("submit", preview);
  $("weather-form").addEventListener("submit", uploadWeather);
  $("schedule-form").addEventListener("submit", saveSchedule);
  const fresh = () => {
    map.setLayer("today", null);
    $("day-summary").textContent = "";
    return Promise.all([loadBalance(), loadWeather()]);
  };
  on("field", () => Promise.all([fresh(), loadSchedule()]));
  on("cruise", fresh);
  on("readings", fresh);
}
