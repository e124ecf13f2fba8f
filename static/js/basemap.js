// The field on a real basemap (Leaflet, vendored): at its true position and rotation, over
// tiles from the URL the server is configured with (none by default: no internet needed).
// It shows what the canvas map shows of the plan: terrain, route, drive, S and T, rover.
import * as L from "/vendor/leaflet/leaflet-src.esm.js";
import { ROUTE_COLOUR, TERRAIN } from "./map.js";

const FILL = Object.fromEntries(
  Object.values(TERRAIN).map((t) => [t.name, `rgb(${t.rgb.join(",")})`]),
);

/** Grid coordinates (cell (r, c) spans r..r+1, c..c+1) to [lat, lon]: the locator inverted. */
export function latlonOf(locator, row, col) {
  const l = locator, det = l.drow_dlat * l.dcol_dlon - l.drow_dlon * l.dcol_dlat;
  const dr = row - l.row0, dc = col - l.col0;
  return [l.lat0 + (l.dcol_dlon * dr - l.drow_dlon * dc) / det, l.lon0 + (-l.dcol_dlat * dr + l.drow_dlat * dc) / det];
}

/** One multipolygon per terrain class: each row's runs of that class as quadrilaterals. */
function terrainRings(field) {
  const rings = {};
  field.grid.forEach((line, r) => {
    let c0 = 0;
    for (let c = 1; c <= line.length; c++) {
      const name = TERRAIN[line[c0]]?.name;
      if (c < line.length && TERRAIN[line[c]]?.name === name) continue;
      if (name && name !== "ground") {
        const at = (rr, cc) => latlonOf(field.locator, rr, cc);
        (rings[name] ??= []).push([[at(r, c0), at(r, c), at(r + 1, c), at(r + 1, c0)]]);
      }
      c0 = c;
    }
  });
  return rings;
}

export class BaseMap {
  constructor(element, note, mapView) {
    this.element = element;
    this.note = note;
    this.view = mapView;
    this.map = null;
    this.fieldId = null;
    this.terrain = L.layerGroup();
    this.plan = L.layerGroup();
    this.config = null;
  }

  /** Show the basemap (first time: make it, with the server's tile settings). */
  async open(config) {
    this.element.hidden = false;
    if (!this.map) {
      this.config = config;
      this.map = L.map(this.element, { zoomSnap: 0.25, maxZoom: 24 });
      if (config.tile_url) {
        L.tileLayer(config.tile_url, { maxZoom: 24, maxNativeZoom: 19, attribution: config.tile_attribution }).addTo(this.map);
      }
      this.terrain.addTo(this.map);
      this.plan.addTo(this.map);
      L.control.scale({ metric: true, imperial: false }).addTo(this.map);
    }
    this.note.textContent = config.tile_url
      ? ""
      : "No basemap tiles are configured (FIELDANT_TILE_URL): the field is drawn at its true position and rotation, on a blank ground.";
    this.map.invalidateSize();
    this.fieldId = null; // draw the field again and fit it
    this.sync();
  }

  fit() {
    if (this.outline) this.map.fitBounds(this.outline.getBounds(), { padding: [20, 20] });
  }

  close() {
    this.element.hidden = true;
    this.note.textContent = "";
  }

  get shown() {
    return this.map !== null && !this.element.hidden;
  }

  /** The field's four corners, north-west first, clockwise on the grid ([lat, lon]). */
  corners(field = this.view.field) {
    const at = (r, c) => latlonOf(field.locator, r, c);
    return [at(0, 0), at(0, field.cols), at(field.rows, field.cols), at(field.rows, 0)];
  }

  /** Draw what the canvas map holds now: the field when it changed, the plan and rover always. */
  sync() {
    const field = this.view.field;
    if (!this.shown || !field) return;
    if (this.fieldId !== field.id || this.revision !== field.revision) {
      this.fieldId = field.id;
      this.revision = field.revision;
      this.terrain.clearLayers();
      for (const [name, rings] of Object.entries(terrainRings(field))) {
        L.polygon(rings, { stroke: false, fillColor: FILL[name], fillOpacity: 0.75, interactive: false }).addTo(this.terrain);
      }
      this.outline = L.polygon(this.corners(field), { color: "#111", weight: 1, fill: false, interactive: false });
      this.outline.addTo(this.terrain);
      this.fit();
    }
    this.plan.clearLayers();
    const at = (r, c) => latlonOf(field.locator, r, c);
    const L_ = this.view.layers;
    if (L_.drive) {
      L.polyline(L_.drive.track.map((p) => at(p.row, p.col)), { color: "#111", weight: 2, dashArray: "6 4", interactive: false }).addTo(this.plan);
    }
    const [route] = L_.routes;
    this.route = route
      ? L.polyline(route.map(([r, c]) => at(r + 0.5, c + 0.5)), { color: ROUTE_COLOUR, weight: 4, interactive: false }).addTo(this.plan)
      : null;
    for (const [key, letter] of [["start", "S"], ["target", "T"]]) {
      const m = this.view.marks[key];
      if (m) {
        L.circleMarker(at(m[0] + 0.5, m[1] + 0.5), { radius: 8, color: "#111", weight: 2, fillColor: "#fff", fillOpacity: 1 })
          .bindTooltip(letter, { permanent: true, direction: "center", className: "mark" }).addTo(this.plan);
      }
    }
    if (L_.rover?.lat != null) {
      L.circleMarker([L_.rover.lat, L_.rover.lon], { radius: 6, color: "#ffeb3b", weight: 2, fillColor: "#111", fillOpacity: 1 }).addTo(this.plan);
    }
  }
}
