// Campaigns: cruises in a row, each planned from what the ones before it recorded, with
// the plan form's settings; between its start and target and back, or from wherever the
// rover is into the crop the field needs most (the server chooses).
import { api, say } from "../api.js";
import { $, emit, ENDED, state } from "../store.js";
import { planRequest } from "./planning.js";

let source = null;

async function submit(e) {
  e.preventDefault();
  say($("campaign-error"));
  const f = e.target.elements;
  try {
    if (!state.field) throw new Error("Select or upload a field first.");
    const plan = planRequest($("plan-form").elements, { ends: f.ends.value === "fixed" });
    delete plan.rounds; // one round a cruise, and the campaign alternates the ends itself
    delete plan.continuation;
    const body = { cruises: Number(f.cruises.value), plan };
    // An irrigation day: the cruises are the most it drives; it ends when nothing is needy.
    if (f.ends.value === "day") body.day = { working_minutes: Number(f.working_minutes.value) };
    const campaign = await api(`/fields/${state.field.id}/campaigns`, { method: "POST", json: body });
    watch(campaign);
  } catch (err) {
    say($("campaign-error"), err);
  }
}

function describe(c) {
  const step = c.step ? `, cruise ${c.done + 1}: ${c.step}` : "";
  const outcome = c.outcome ? ` (${c.outcome})` : "";
  return `Campaign #${c.id} ${c.state}: ${c.done} of ${c.cruises} cruises recorded${step}${outcome}`;
}

function watch(campaign) {
  if (source) source.close();
  const bar = $("campaign-progress"), label = $("campaign-state"), cancel = $("cancel-campaign");
  let done = campaign.done, shown = null;
  const show = (c) => {
    bar.max = c.cruises;
    bar.value = c.done;
    label.textContent = describe(c);
    cancel.disabled = ENDED.has(c.state);
    const ours = state.field && state.field.id === c.field_id;
    const planned = c.step && c.step !== "planning" ? c.plan_ids.at(-1) : null;
    if (ours && planned && planned !== shown) {
      shown = planned; // the cruise's plan is done: show the route the rover drives
      emit("plan-finished", planned);
    }
    if (c.done > done) {
      done = c.done;
      if (ours) emit("cruise");
    }
  };
  show(campaign);
  cancel.onclick = async () => {
    try {
      show(await api(`/campaigns/${campaign.id}/cancel`, { method: "POST" }));
    } catch (err) {
      say($("campaign-error"), err);
    }
  };
  source = new EventSource(`/api/campaigns/${campaign.id}/events`);
  source.addEventListener("progress", (e) => show(JSON.parse(e.data)));
  source.addEventListener("end", (e) => {
    source.close();
    cancel.disabled = true;
    const c = JSON.parse(e.data);
    show(c);
    if (c.error) say($("campaign-error"), new Error(`The campaign stopped: ${c.error}`));
  });
}

export function init() {
  $("campaign-form").addEventListener("submit", submit);
}
