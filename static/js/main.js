// The operator's dashboard: one map and the panels around it (static/js/panels), which
// share the store (store.js) and speak to each other only through its page events.
import { api, say } from "./api.js";
import { BaseMap } from "./basemap.js";
import { LEGEND, MapView } from "./map.js";
import * as campaigns from "./panels/campaigns.js";
import * as cruises from "./panels/cruises.js";
import * as fields from "./panels/fields.js";
import * as planning from "./panels/planning.js";
import * as readings from "./panels/readings.js";
import * as results from "./panels/results.js";
import * as rover from "./panels/rover.js";
import * as seasons from "./panels/seasons.js";
import * as water from "./panels/water.js";
import { $ } from "./store.js";

const map = new MapView($("map"), { onHover: readings.showHover, onClick: planning.pickCell });
window.fieldantMap = map; // for the browser tests: map.cellCenter(r, c)
const basemap = new BaseMap($("basemap"), $("basemap-note"), map);
window.fieldantBasemap = basemap;
map.onDraw = () => basemap.sync();
$("layer-basemap").addEventListener("change", async (e) => {
  // The canvas is the working map (clicks, hover); the basemap shows where it all lies.
  $("map").hidden = e.target.checked;
  if (!e.target.checked) {
    basemap.close();
    return;
  }
  try {
    await basemap.open(await api("/config"));
  } catch (err) {
    say($("map-error"), err);
  }
});

for (const name of ["drought", "balance", "visits", "sensors", "water", "given", "today"]) {
  $(`layer-${name}`).addEventListener("change", (e) => {
    map.show[name] = e.target.checked;
    map.draw();
  });
}
for (const { name, css } of LEGEND) {
  const swatch = Object.assign(document.createElement("span"), { className: "swatch" });
  swatch.style.background = css;
  const item = document.createElement("li");
  item.append(swatch, name);
  $("legend").append(item);
}
$("zoom-in").addEventListener("click", () => (basemap.shown ? basemap.map.zoomIn() : map.zoom(1.25)));
$("zoom-out").addEventListener("click", () => (basemap.shown ? basemap.map.zoomOut() : map.zoom(0.8)));
$("zoom-fit").addEventListener("click", () => (basemap.shown ? basemap.fit() : map.fit()));

// On a tablet the map panel sticks to the top; anything scrolled to (a panel, a message)
// must land below it, not under it: the browser keeps scroll-padding-top clear.
new ResizeObserver(([entry]) => {
  const sticky = getComputedStyle(entry.target).position === "sticky";
  document.documentElement.style.setProperty("--sticky-map", sticky ? `${entry.target.offsetHeight}px` : "0px");
}).observe($("map-panel"));

for (const panel of [fields, readings, planning, results, cruises, rover, campaigns, seasons, water]) panel.init(map);

fields.loadFields().catch((err) => say($("map-error"), err));
rover.watchRover().catch((err) => say($("rover-error"), err));
