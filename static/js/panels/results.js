// A field's plans and their results: the route and water on the map, the metrics, the
// convergence chart, downloads, and the Bayesian colony beside the classic one.
import { api, listAll } from "../api.js";
import { convergenceChart } from "../charts.js";
import { gridOf } from "../map.js";
import { $, ask, driveText, emit, on, state } from "../store.js";

let map;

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
    map.layers.drive = null;
    map.setLayer("water", null);
    for (const id of ["metrics", "convergence", "downloads", "round-select", "compare"]) $(id).textContent = "";
    $("metrics").textContent = "No finished plan for this field yet.";
    $("upload-mission").disabled = true;
    emit("round");
  }
}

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
  compare(plan);
}

function showRound() {
  const plan = state.plan;
  const results = plan?.results;
  $("upload-mission").disabled = !results || Boolean(state.rover?.recording);
  emit("round");
  if (!results) {
    // A cancelled or failed plan has no routes: the map must not keep another plan's.
    map.layers.routes = [];
    map.layers.drive = null;
    map.setLayer("water", null);
    for (const id of ["convergence", "downloads"]) $(id).textContent = "";
    $("metrics").textContent = plan ? `Plan #${plan.id} is ${plan.status}.` : "";
    return;
  }
  const r = results[state.round - 1];
  map.layers.routes = [r.path, ...results.filter((_, k) => k !== state.round - 1).map((x) => x.path)];
  map.layers.drive = driveLayer(r.drive);
  const water = state.field.grid.map((row) => new Array(row.length).fill(0));
  for (const s of r.irrigation) water[s.row][s.col] += s.litres;
  map.setLayer("water", water);
  const rows = [
    ...driveRows(r),
    ["route length", `${r.length_m.toFixed(1)} m (${r.length.toFixed(1)} cells)`],
    ["optimal", `${r.optimal_length_m.toFixed(1)} m`], ["ratio to optimal", r.ratio.toFixed(3)],
    ["coverage this round", `${(100 * r.coverage).toFixed(1)} %`],
    ["coverage in total", `${(100 * r.total_coverage).toFixed(1)} %`],
    ["litres planned", r.litres.toFixed(1)], ["water saved", `${(100 * r.water_saved).toFixed(1)} %`],
    ["litres on estimated soil", r.estimated_share == null ? "not reported" : `${(100 * r.estimated_share).toFixed(0)} %`],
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

/** The drive on the map: its track in grid cells, and where it stands to refill. */
function driveLayer(drive) {
  if (!drive) return null;
  const locator = state.field.locator;
  return {
    track: drive.track.map(([lat, lon]) => gridOf(locator, lat, lon)),
    refills: drive.waypoints
      .filter((w) => w.kind === "stop" && w.hold > 0 && (w.refill_s > 0 || w.hold_flow === 0))
      .map((w) => ({ row: w.row + 0.5, col: w.col + 0.5 })),
  };
}

/** The headline: what the rover will do (the upload dialog says it again, or how the
 * mission, routed for the rover's real heading, differs). */
export function driveRows(r) {
  if (!r.drive) return [["drive", `none: ${r.drive_error ?? "not planned"}`]];
  const d = r.drive;
  const rows = [["rover drives", `${driveText(d.metres, d.seconds, d.litres)}, ${r.refills} refill trip(s)`]];
  if (d.cramped_end) {
    rows.push(["room at the end", `${d.end_room_m.toFixed(1)} m, less than a turning circle: ` +
      "the rover may have to be turned by hand before its next cruise (a target farther from " +
      "edges and obstacles avoids it)"]);
  }
  return rows;
}

/** Plans whose results can stand side by side: same ends, rounds, continuation, and made
 * from the same field revision, cruises and readings (their `params.history`). */
function comparable(a, b) {
  const same = (x, y) => JSON.stringify(x) === JSON.stringify(y);
  return a.params.history && same(a.start, b.start) && same(a.target, b.target) && a.rounds === b.rounds &&
    a.params.continuation === b.params.continuation && same(a.params.history, b.params.history);
}

const ALGORITHM = { bayes: "Bayesian", classic: "classic" };

function compare(plan) {
  const box = $("compare");
  box.textContent = "";
  const wanted = ask("compare");
  if (!plan?.results) return;
  const other = state.plans.filter((p) => p.status === "done" && p.algorithm !== plan.algorithm && comparable(plan, p)).at(-1);
  if (!other) {
    const them = plan.algorithm === "bayes" ? "classic" : "Bayesian";
    box.textContent = `No ${them} plan with this plan's start, target, rounds and history to compare with: plan one with the ${them} colony to see them side by side.`;
    return;
  }
  api(`/plans/${other.id}`).then((o) => {
    if (!wanted()) return;
    const h = plan.params.history;
    const table = document.createElement("table");
    const caption = table.createCaption();
    caption.textContent = `Plan #${plan.id} (${ALGORITHM[plan.algorithm]}) beside plan #${o.id} (${ALGORITHM[o.algorithm]}): ` +
      `from (${plan.start}) to (${plan.target}), ${plan.rounds} round(s), both made from ${h.cruises} cruise(s) and ${h.readings} reading(s)`;
    table.insertAdjacentHTML("beforeend", `<tr><th>round</th><th>route m, #${plan.id} / #${o.id}</th><th>litres</th><th>coverage in total</th></tr>`);
    for (let k = 0; k < plan.rounds; k++) {
      const a = plan.results[k], b = o.results[k];
      const tr = table.insertRow();
      tr.insertCell().textContent = k + 1;
      tr.insertCell().textContent = `${a.length_m.toFixed(1)} / ${b.length_m.toFixed(1)}`;
      tr.insertCell().textContent = `${a.litres.toFixed(1)} / ${b.litres.toFixed(1)}`;
      tr.insertCell().textContent = `${(100 * a.total_coverage).toFixed(1)} % / ${(100 * b.total_coverage).toFixed(1)} %`;
    }
    box.append(table);
  }).catch((err) => { if (wanted()) box.textContent = err.message; });
}

export function init(mapView) {
  map = mapView;
  $("plan-select").addEventListener("change", (e) => showPlan(Number(e.target.value)));
  $("round-select").addEventListener("change", (e) => { state.round = Number(e.target.value); showRound(); });
  on("field", () => loadPlans());
  on("plan-finished", (id) => loadPlans(id));
}
