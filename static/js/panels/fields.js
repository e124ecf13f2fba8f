// The token box and the fields panel: list, select, correct, delete, upload with a preview.
import { api, listAll, say, setToken, token, tokenOpens } from "../api.js";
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
  if (!list.dataset.loaded) $("upload").open = fields.length === 0; // a first field; then out of the way
  list.dataset.loaded = "true";
  const id = selectId ?? state.field?.id ?? fields[0]?.id;
  if (id !== undefined) await selectField(id, { again: true });
}

let selecting = null; // the field being (or last) selected

/** Select field `id`; a click on the field already shown (or on its way) does nothing,
 * unless `again` (after an upload or a correction) asks for its new state. */
async function selectField(id, { again = false } = {}) {
  if (!again && selecting === id) return;
  selecting = id;
  say($("map-error"));
  const wanted = ask("field");
  try {
    const field = await api(`/fields/${id}`);
    if (!wanted()) return;
    state.field = field;
    for (const li of $("field-list").children) li.setAttribute("aria-current", String(Number(li.dataset.id) === id));
    $("delete-field").disabled = false;
    fillCorrection(field);
    map.setField(field);
    const loaded = emit("field"); // its listeners start now: the map's ends are the field's
    const where = field.located ? "" : " (at the demo location: set its corner under Correct this field)";
    $("field-title").textContent = `${field.name}: ${field.rows}x${field.cols} cells of ${field.cell_size} m${where}`;
    await loaded;
  } catch (err) {
    selecting = null; // a click may try again
    say($("map-error"), err);
  }
}

/** What "Correct this field" can change (`PATCH /api/fields/{id}`). */
const CORRECTABLE = ["name", "cell_size", "lat", "lon", "rotation", "field_capacity", "wilting_point", "dry_rate_per_day"];

/** The correction form holds the selected field's values. */
function fillCorrection(field) {
  const f = $("edit-form").elements;
  for (const name of CORRECTABLE) {
    f[name].value = field[name];
  }
  $("edit-form").hidden = false;
  say($("edit-state"));
}

async function correct(e) {
  e.preventDefault();
  const f = e.target.elements, field = state.field;
  say($("edit-state"));
  const changes = {};
  for (const name of CORRECTABLE) {
    const value = name === "name" ? f[name].value : Number(f[name].value);
    if (value !== field[name]) changes[name] = value;
  }
  if (!Object.keys(changes).length) {
    $("edit-state").textContent = "Nothing to change.";
    return;
  }
  try {
    const fixed = await api(`/fields/${field.id}`, { method: "PATCH", json: changes });
    await loadFields(fixed.id);
    $("edit-state").textContent = fixed.revision > field.revision
      ? `Saved. Readings were placed again; plans made before this are out of date: plan again.`
      : "Saved.";
  } catch (err) {
    say($("edit-state"), err);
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
  const image = file.type.startsWith("image/");
  $("image-size").hidden = !image;
  if (image) {
    const img = document.createElement("img");
    img.alt = "preview of the uploaded map";
    img.src = URL.createObjectURL(file);
    img.addEventListener("load", () => {
      // One cell a pixel unless told otherwise: say so, so a photo is not a 640x640 field.
      const f = $("upload-form").elements;
      if (!f.rows.value) f.rows.placeholder = String(img.naturalHeight);
      if (!f.cols.value) f.cols.placeholder = String(img.naturalWidth);
      box.append(document.createTextNode(`${img.naturalHeight} x ${img.naturalWidth} pixels: one cell a pixel unless you give rows and columns`));
    });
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
  // Empty optional boxes are left to the server's defaults (and a field with no corner
  // is flagged as at the demo location).
  for (const [key, value] of [...form.entries()]) if (value === "") form.delete(key);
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
  $("token-form").addEventListener("submit", async (e) => {
    e.preventDefault();
    const value = $("token").value;
    try {
      if (!(await tokenOpens(value))) {
        $("token-state").textContent = "not the server's token: not saved (it is in data/api-token)";
        return;
      }
    } catch {
      $("token-state").textContent = "the server cannot be reached to check it";
      return;
    }
    setToken(value);
    $("token-state").textContent = "saved: changes are allowed";
  });
  $("edit-form").addEventListener("submit", correct);
  $("delete-field").addEventListener("click", deleteField);
  $("upload-file").addEventListener("change", preview);
  $("upload-form").addEventListener("submit", upload);
}
