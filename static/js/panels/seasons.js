// The season simulator: a month (or more) of simulated days on the selected field's map,
// FieldAnt's irrigation day (from the plan form's start) against the farmer's uniform ET
// replacement, a full root zone every day, no water, the classic colony (start to target)
// and an oracle that knows the soils (what is possible).
import { api, say } from "../api.js";
import { seasonChart } from "../charts.js";
import { $, ask, ENDED, on, state } from "../store.js";
import { planRequest } from "./planning.js";

const NAMES = {
  day: "FieldAnt's irrigation day", uniform: "farmer's schedule (ET replacement)", full: "full root zone daily",
  none: "no water", classic: "classic colony", bayes: "one Bayesian cruise a day", oracle: "oracle (knows the soils)",
};
let source = null;

async function submit(e) {
  e.preventDefault();
  say($("season-error"));
  const f = e.target.elements;
  try {
    if (!state.field) throw new Error("Select or upload a field first.");
    const plan = planRequest($("plan-form").elements);
    const body = { start: plan.start, target: plan.target, days: Number(f.days.value), rover: f.rover.value };
    if (f.season_seed.value) body.seed = Number(f.season_seed.value);
    watch(await api(`/fields/${state.field.id}/seasons`, { method: "POST", json: body }));
  } catch (err) {
    say($("season-error"), err);
  }
}

function watch(season) {
  if (source) source.close();
  const bar = $("season-progress"), label = $("season-state"), cancel = $("cancel-season");
  const show = (job) => {
    bar.max = job.total || 1;
    bar.value = job.done;
    const how = season.rover === "sim" ? ", driven by the simulated rover" : "";
    label.textContent = `Season #${season.id} (${season.days} days, seed ${season.seed}${how}): ` +
      `${job.state}, ${job.done} of ${job.total} simulated days`;
    cancel.disabled = ENDED.has(job.state);
  };
  show(season.job);
  cancel.onclick = () => api(`/jobs/${season.job.id}/cancel`, { method: "POST" }).catch((err) => say($("season-error"), err));
  source = new EventSource(`/api/jobs/${season.job.id}/events`);
  source.addEventListener("progress", (e) => show(JSON.parse(e.data)));
  source.addEventListener("end", async (e) => {
    source.close();
    cancel.disabled = true;
    const job = JSON.parse(e.data);
    show(job);
    if (job.error) say($("season-error"), new Error(`The season stopped: ${job.error}`));
    if (job.state === "done") render(await api(`/seasons/${season.id}`));
  });
}

function render(season) {
  const table = $("season-totals");
  table.textContent = "";
  if (!season || !season.runs) return;
  const head = table.insertRow();
  const farmer = season.runs.find((r) => r.algorithm === "uniform");
  for (const h of ["", "stressed cell-days", "litres", "vs farmer", "drained L", "km driven", "refills"]) {
    head.append(Object.assign(document.createElement("th"), { textContent: h }));
  }
  for (const run of season.runs) {
    const t = run.totals, row = table.insertRow();
    const versus = farmer && farmer.totals.litres > 0
      ? `${Math.round(100 * (t.litres / farmer.totals.litres - 1))} %` : "";
    for (const v of [NAMES[run.algorithm], t.stressed_cell_days, t.litres.toFixed(0), versus,
      t.drained_litres.toFixed(0), t.km.toFixed(2), t.refills]) {
      row.insertCell().textContent = v;
    }
  }
  table.createCaption().textContent = `Season #${season.id}: ${season.days} days from (${season.start}), ` +
    `${season.probes} probes, seed ${season.seed}. A stressed cell-day is a crop cell past its soil's stress ` +
    `threshold at a day's end; "vs farmer" is litres against the uniform ET replacement; drained is water ` +
    `given past field capacity.`;
  seasonChart($("season-stressed"), season.runs, "stressed", "Stressed crop cells", NAMES);
  seasonChart($("season-litres"), season.runs, "litres", "Litres", NAMES);
  seasonChart($("season-metres"), season.runs, "metres", "Metres driven", NAMES);
  seasonChart($("season-coverage"), season.runs, "coverage", "Share of crop watered", NAMES);
}

async function showLatest() {
  const wanted = ask("seasons");
  render(null);
  $("season-state").textContent = "";
  if (!state.field) return;
  const seasons = await api(`/fields/${state.field.id}/seasons`);
  if (!wanted()) return;
  const latest = seasons.find((s) => s.runs);
  if (latest) render(latest);
}

export function init() {
  $("season-form").addEventListener("submit", submit);
  on("field", () => showLatest().catch((err) => say($("season-error"), err)));
}
