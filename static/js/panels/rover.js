// The rover: its state as the server has it (every tab alike), mission upload with a
// confirmation, start, stop, and the end of a mission with its cruise.
import { api, say } from "../api.js";
import { gridOf } from "../map.js";
import { $, driveText, emit, on, state } from "../store.js";

let map;

const toGrid = (lat, lon) => gridOf(state.field.locator, lat, lon);

function showRover(s) {
  state.rover = s;
  const dl = $("rover-state");
  const items = [
    ["link", s.connected ? `connected (${s.url})` : `not connected${s.error ? `: ${s.error}` : s.url ? ` (${s.url})` : ""}`],
    ["position", s.lat != null ? `${s.lat.toFixed(6)}, ${s.lon.toFixed(6)}` : "-"],
    ["heading", s.heading != null ? `${Math.round(s.heading)} deg` : "-"],
    ["armed", s.armed ? "yes" : "no"], ["mode", s.mode ?? "-"],
    ["battery", s.battery != null ? `${Math.round(100 * s.battery)} %` : "-"],
    ["pump", s.pump == null ? "-" : s.pump > 0 ? `on (${Math.round(100 * s.pump)} %)` : "off"],
    ["mission", missionText(s)],
  ];
  if (s.time_left_s != null) items.push(["time left", duration(s.time_left_s)]);
  if (s.manoeuvre) items.push(["manoeuvre", s.manoeuvre]);
  if (s.moved_after_end_m != null) {
    items.push(["after the end", `moved ${s.moved_after_end_m.toFixed(1)} m: held`]);
  }
  if (s.lost_for_s) items.push(["lost for", `${Math.round(s.lost_for_s)} s`]);
  dl.textContent = "";
  for (const [k, v] of items) {
    dl.append(Object.assign(document.createElement("dt"), { textContent: k }),
              Object.assign(document.createElement("dd"), { textContent: v }));
  }
  if (state.field && s.lat != null) {
    map.layers.rover = { ...toGrid(s.lat, s.lon), heading: s.heading, lat: s.lat, lon: s.lon };
    map.draw();
  }
  // Under the map, so the map and the rover's state are in view together.
  const left = s.time_left_s != null ? `, ${duration(s.time_left_s)} left` : "";
  $("rover-strip").textContent = s.connected
    ? `Rover: ${s.manoeuvre ?? missionText(s)}${left}, pump ${s.pump > 0 ? `on (${Math.round(100 * s.pump)} %)` : "off"}, ${s.mode ?? "-"}`
    : `Rover: not connected${s.error ? ` (${s.error})` : ""}`;
  $("mission-progress").max = s.parts || 1;
  $("mission-progress").value = s.recording ? (s.part || 0) : 0;
  // The mission as the server has it: a fresh page (another tab, a tablet) learns it here.
  if (s.mission_id && (!state.mission || state.mission.id !== s.mission_id)) {
    refreshMission(s.mission_id).catch(() => {});
  }
  const running = s.recording || (state.mission && state.mission.state === "running")
    || ACTIVE.has(s.phase);
  $("start-mission").disabled = !(state.mission && state.mission.state === "uploaded" && s.connected);
  // Stop works in every state: a mission in any phase, a manoeuvre, an armed rover.
  $("stop-mission").disabled = !(s.connected && (running || s.armed || s.manoeuvre));
  // One mission at a time: the server refuses an upload while one runs.
  $("upload-mission").disabled = running || !state.plan?.results;
  const start = roundStart();
  const away = start && s.lat != null && state.field
    ? Math.hypot(...(({ row, col }) => [row - 0.5 - start[0], col - 0.5 - start[1]])(toGrid(s.lat, s.lon)))
    : 0;
  $("transit-mission").disabled = running || !s.connected || away < 1.5;
  $("transit-mission").title = start ? `to cell ${start}, where round ${state.round} starts` : "";
  if (state.wasRecording && !s.recording && state.mission) awaitEnd(state.mission.id);
  state.wasRecording = s.recording;
}

// Phases in which a mission runs on the rover (app/rover/machine.py).
const ACTIVE = new Set(["starting", "driving", "recovering", "spraying", "refilling", "advancing", "braking"]);
const PHASE_WORDS = {
  starting: "starting", driving: "driving", recovering: "back onto its route",
  spraying: "spraying standing", refilling: "refilling", advancing: "on to its next part",
  braking: "braking to a stop",
};

function missionText(s) {
  if (!s.mission_id) return s.phase && !ACTIVE.has(s.phase) ? `none (the last ${s.phase})` : "none";
  const part = s.parts ? `, part ${s.part ?? 0} of ${s.parts}` : "";
  const phase = PHASE_WORDS[s.phase] ?? (s.recording ? "driving" : "uploaded");
  const hold = s.holding ? ` ${Math.round(s.hold_left_s ?? 0)} s` : "";
  return `#${s.mission_id} ${phase}${hold}${part}`;
}

/** Seconds as "12 s", "4 min 05 s" or "1 h 02 min". */
function duration(seconds) {
  const s = Math.max(0, Math.round(seconds));
  if (s < 60) return `${s} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, "0")} s`;
  return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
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
  if (state.field) emit("cruise");
  showRover(state.rover);
}

export async function watchRover() {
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

async function uploadMission() {
  say($("rover-error"));
  const plan = state.plan;
  try {
    const p = await api(`/plans/${plan.id}/rounds/${state.round}/mission/preview`);
    // The mission is routed for the rover's real heading: a start turn can add a little
    // to the plan's forecast, and the dialog says so rather than show two numbers silently.
    const mission = driveText(p.distance_m, p.seconds, p.litres);
    const d = plan.results?.[state.round - 1]?.drive;
    const planned = d ? driveText(d.metres, d.seconds, d.litres) : mission;
    const differs = planned === mission ? "" : ` The plan said ${planned}: the mission is routed from the way the rover faces now.`;
    $("confirm-text").textContent = `Plan #${plan.id}, round ${state.round}: ${p.waypoints} waypoints (${p.count} mission items, ${p.stops} stops), ${mission}.${differs}`;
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
}

/** The cell the selected round's route starts on. */
function roundStart() {
  const r = state.plan?.results?.[state.round - 1];
  return r && r.path && r.path.length ? r.path[0] : null;
}

async function driveToStart() {
  say($("rover-error"));
  const to = roundStart();
  if (!to) return; // the plan changed under the click: the button is disabled again
  const dialog = $("confirm-upload");
  $("confirm-text").textContent = `Drive the rover to cell (${to}), where round ${state.round} of plan #${state.plan.id} starts, pump off, the shortest way it can drive?`;
  dialog.returnValue = "";
  dialog.showModal();
  dialog.addEventListener("close", async () => {
    if (dialog.returnValue !== "ok") return;
    $("mission-state").textContent = "Uploading the drive to the start...";
    try {
      const m = await api(`/fields/${state.field.id}/transit`, { method: "POST", json: { to } });
      state.mission = await api(`/missions/${m.id}/start`, { method: "POST" });
      $("mission-state").textContent = `Mission #${m.id} (to the start, ${m.distance_m.toFixed(0)} m, pump off): ${state.mission.state}`;
      showRover(await api("/rover"));
    } catch (err) {
      $("mission-state").textContent = "";
      say($("rover-error"), err);
    }
  }, { once: true });
}

async function startMission() {
  say($("rover-error"));
  try {
    state.mission = await api(`/missions/${state.mission.id}/start`, { method: "POST" });
    $("mission-state").textContent = `Mission #${state.mission.id}: ${state.mission.state}`;
  } catch (err) {
    say($("rover-error"), err);
  }
}

async function stopMission() {
  // Stop whatever the rover does: the mission it drives (named or not: another tab's,
  // one taken up after a restart), a manoeuvre, or an armed rover with none.
  say($("rover-error"));
  const driving = state.rover?.mission_id ?? (state.mission?.state === "running" ? state.mission.id : null);
  try {
    const s = await api("/rover/stop", { method: "POST" });
    const id = s.phase === "stopped" ? driving : null;
    if (id) {
      state.mission = await api(`/missions/${id}`);
      $("mission-state").textContent = `Mission #${id} stopped (${s.stopped}).`;
    } else {
      $("mission-state").textContent = `Rover stopped (${s.stopped}): disarmed, pump off.`;
    }
    showRover(await api("/rover"));
    if (state.field) emit("cruise");
  } catch (err) {
    say($("rover-error"), err);
  }
}

export function init(mapView) {
  map = mapView;
  $("upload-mission").addEventListener("click", uploadMission);
  $("start-mission").addEventListener("click", startMission);
  $("stop-mission").addEventListener("click", stopMission);
  $("transit-mission").addEventListener("click", driveToStart);
  on("round", () => showRover(state.rover));
}
