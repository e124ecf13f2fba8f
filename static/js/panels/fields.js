// The token box and the fields panel: list, select, delete, upload with a preview.
import { api, listAll, say, setToken, token } from "../api.js";
import { TERRAIN, terrainImage } from "../map.js";
import { $, ask, emit, state } from "../store.js";

let map;

export async function loadFields(selectId) {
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
    await emit("field");
  } catch (err) {
    say($("map-error"), err);
  }
}

async function deleteField() {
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
}

async function preview() {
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
}

async function upload(e) {
  e.preventDefault();
  say($("upload-error"));
  const form = new FormData(e.target);
  try {
    const field = await api("/fields/upload", { method: "POST", form });
    await loadFields(field.id);
  } catch (err) {
    say($("upload-error"), err);
  }
}

export function init(mapView) {
  map = mapView;
  $("token").value = token();
  $("token-state").textContent = token() ? "saved" : "";
  $("token-form").addEventListener("submit", (e) => {
    e.preventDefault();
    setToken($("token").value);
    $("token-state").textContent = "saved";
  });
  $("delete-field").addEventListener("click", deleteField);
  $("upload-file").addEventListener("change", preview);
  $("upload-form").addEventListener("submit", upload);
}
