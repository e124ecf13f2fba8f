// Planning: start and target from the map or typed, the plan form, the job's progress.
import { api, say } from "../api.js";
import { TERRAIN } from "../map.js";
import { $, emit, ENDED, on, state } from "../store.js";

let map;

export function pickCell([r, c]) {
  const form = $("plan-form");
  const terrain = TERRAIN[state.field?.grid[r][c]]?.name;
  if (terrain === "water" || terrain === "obstacle") {
    say($("plan-error"), new Error(`Cell (${r}, ${c}) is ${terrain}: the rover cannot drive there. Pick a crop, ground or road cell as the ${state.pickNext}.`));
    return;
  }
  say($("plan-error"));
  form.elements[state.pickNext].value = `${r},${c}`;
  map.marks[state.pickNext] = [r, c];
  state.pickNext = state.pickNext === "start" ? "target" : "start";
  map.draw();
}

function cellOf(text, what) {
  const m = /^\s*(\d+)\s*,\s*(\d+)\s*$/.exec(text);
  if (!m) throw new Error(`${what}: write the cell as row,col (for example 0,2), or click the map.`);
  return [Number(m[1]), Number(m[2])];
}

/** The plan request the form `f` (its elements) says; without start and target unless `ends`. */
export function planRequest(f, { ends = true } = {}) {
  const body = ends ? { start: cellOf(f.start.value, "Start"), target: cellOf(f.target.value, "Target") } : {};
  Object.assign(body, {
    rounds: Number(f.rounds.value), algorithm: f.algorithm.value,
    colony: { ants: Number(f.ants.value), iterations: Number(f.iterations.value), alpha: Number(f.alpha.value),
              beta: Number(f.beta.value), rho: Number(f.rho.value), q0: Number(f.q0.value),
              patience: Number(f.patience.value) },
    continuation: f.continuation.value,
    estimate: { dose_quantile: Number(f.dose_quantile.value) },
  });
  if (f.seed.value) body.seed = Number(f.seed.value);
  return body;
}

async function submit(e) {
  e.preventDefault();
  say($("plan-error"));
  try {
    if (!state.field) throw new Error("Select or upload a field first.");
    const body = planRequest(e.target.elements);
    const plan = await api(`/fields/${state.field.id}/plans`, { method: "POST", json: body });
    watchJob(plan);
  } catch (err) {
    say($("plan-error"), err);
  }
}

/** "running: round 2 of 3, iteration 140 of 300 in all, about 12 s left". */
export function progressText(j, rounds, since) {
  if (j.state === "queued") return "queued: waiting for a free planner";
  const total = j.total || 1, per = Math.max(1, Math.round(total / rounds));
  if (ENDED.has(j.state)) return `${j.state}: ${j.done} of ${total} iterations`;
  if (j.done === 0) return `running: starting the colony (round 1 of ${rounds})`;
  const round = Math.min(rounds, Math.floor((j.done - 1) / per) + 1);
  const best = j.best_length ? `, this round's best ${j.best_length.toFixed(1)} cells` : "";
  let left = "";
  if (since && j.done > since.done) {
    const seconds = ((performance.now() - since.t) / 1000 / (j.done - since.done)) * (total - j.done);
    left = seconds < 60 ? `, about ${Math.max(1, Math.round(seconds))} s left` : `, about ${Math.round(seconds / 60)} min left`;
  }
  return `running: round ${round} of ${rounds}, iteration ${j.done} of ${total} in all${best}${left}`;
}

function watchJob(plan) {
  const job = plan.job;
  const bar = $("job-progress"), label = $("job-state"), cancel = $("cancel-job");
  cancel.onclick = async () => {
    try { await api(`/jobs/${job.id}/cancel`, { method: "POST" }); } catch (err) { say($("plan-error"), err); }
  };
  const source = new EventSource(`/api/jobs/${job.id}/events`);
  const rounds = plan.rounds || 1;
  let since = null; // when the first iteration was seen: the estimate leaves out start-up
  const show = (j) => {
    bar.max = j.total || 1;
    bar.value = j.done;
    label.textContent = progressText(j, rounds, since);
    if (j.done > 0 && since === null) since = { t: performance.now(), done: j.done };
    cancel.disabled = ENDED.has(j.state);
  };
  show(job);
  source.addEventListener("progress", (e) => show(JSON.parse(e.data)));
  source.addEventListener("end", async (e) => {
    source.close();
    cancel.disabled = true;
    const j = JSON.parse(e.data);
    show(j);
    if (j.state === "failed") say($("plan-error"), new Error(`Planning failed: ${j.error}`));
    await emit("plan-finished", plan.id);
  });
  source.onerror = () => {
    if (source.readyState === EventSource.CLOSED) label.textContent += " (progress stream closed)";
  };
}

/** A newly selected field's start and target: the ones its map file marks (S, T), if any. */
function fieldEnds() {
  const f = $("plan-form").elements, field = state.field;
  for (const key of ["start", "target"]) {
    f[key].value = field[key] ? field[key].join(",") : "";
    map.marks[key] = field[key] ?? null;
  }
  state.pickNext = "start";
}

export function init(mapView) {
  map = mapView;
  $("plan-form").addEventListener("submit", submit);
  on("field", fieldEnds);
}
