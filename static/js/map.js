// The field on a canvas: terrain, layers, route, rover; zoom and pan.
//
// The paper draws roads red; an operator reads red as "no-go", so roads are the colour of
// a dirt track here (image maps are still read in the paper's colours: planner.grid).

export const TERRAIN = {
  "#": { name: "obstacle", rgb: [128, 128, 128] },
  "=": { name: "road", rgb: [196, 164, 120] },
  c: { name: "crop", rgb: [40, 170, 60] },
  "~": { name: "water", rgb: [40, 90, 220] },
  ".": { name: "ground", rgb: [255, 255, 255] },
  S: { name: "ground", rgb: [255, 255, 255] },
  T: { name: "ground", rgb: [255, 255, 255] },
};
export const ROUTE_COLOUR = "#d6139b";

/** What the map's colours mean: terrain, then the layers and marks (the legend under it). */
export const LEGEND = [
  ...["crop", "ground", "road", "obstacle", "water"].map((name) => {
    const rgb = Object.values(TERRAIN).find((t) => t.name === name).rgb;
    return { name, css: `rgb(${rgb.join(",")})` };
  }),
  { name: "route", css: ROUTE_COLOUR },
  { name: "water per cell (deeper: more)", css: "rgb(120,20,200)" },
  { name: "water given by cruises (deeper: more)", css: "rgb(0,150,140)" },
  { name: "drought (redder: drier)", css: "rgb(240,40,30)" },
  { name: "water balance: deficit (browner: drier)", css: "rgb(150,80,20)" },
  { name: "today: to water", css: "rgb(0,190,255)" },
  { name: "today: needy, out of reach", css: "rgb(20,20,20)" },
  { name: "today: needy, out of working time", css: "rgb(255,140,0)" },
  { name: "cruise history", css: "rgb(255,200,0)" },
  { name: "drive with refill trips (dashed), R refill stop", css: "repeating-linear-gradient(90deg,#111 0 4px,#fff 4px 7px)" },
  { name: "S start, T target", css: "#fff" },
  { name: "rover", css: "#111" },
];
/**
 * Where a latitude/longitude lies on the grid, in cells from the north-west corner (cell
 * (r, c) spans r..r+1, c..c+1): the server's geo-reference, linear about the field's
 * centre (FieldDetail.locator).
 */
export function gridOf(locator, lat, lon) {
  const l = locator, dlat = lat - l.lat0, dlon = lon - l.lon0;
  return {
    row: l.row0 + l.drow_dlat * dlat + l.drow_dlon * dlon,
    col: l.col0 + l.dcol_dlat * dlat + l.dcol_dlon * dlon,
  };
}

const ROUTE_COLOURS = [ROUTE_COLOUR, "#ff8c00", "#6a0dad", "#008b8b", "#8b4513"];

/** Paint a text grid into an ImageData of one pixel a cell. */
export function terrainImage(grid) {
  const rows = grid.length, cols = grid[0].length;
  const image = new ImageData(cols, rows);
  for (let r = 0; r < rows; r++) {
    for (let c = 0; c < cols; c++) {
      const rgb = (TERRAIN[grid[r][c]] || { rgb: [0, 0, 0] }).rgb;
      const k = 4 * (r * cols + c);
      image.data.set([rgb[0], rgb[1], rgb[2], 255], k);
    }
  }
  return image;
}

export class MapView {
  constructor(canvas, { onHover, onClick }) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.onHover = onHover;
    this.onClick = onClick;
    this.field = null;
    this.layers = { drought: null, visits: null, sensors: [], water: null, given: null, balance: null, today: null, routes: [], drive: null, rover: null };
    this.show = { drought: false, visits: false, sensors: false, water: true, given: false, balance: false, today: true };
    this.marks = { start: null, target: null };
    this.view = { scale: 1, x: 0, y: 0 };
    this._drag = null;
    this._bind();
    new ResizeObserver(() => this._resize()).observe(canvas);
  }

  setField(field) {
    this.field = field;
    this.layers = { drought: null, visits: null, sensors: [], water: null, given: null, balance: null, today: null, routes: [], drive: null, rover: null };
    this.overlays = {};
    this.marks = { start: null, target: null };
    const off = document.createElement("canvas");
    off.width = field.cols;
    off.height = field.rows;
    off.getContext("2d").putImageData(terrainImage(field.grid), 0, 0);
    this.terrain = off;
    this.fit();
  }

  fit() {
    if (!this.field) return;
    const { width, height } = this.canvas;
    const scale = Math.min(width / this.field.cols, height / this.field.rows);
    this.view = { scale, x: (width - scale * this.field.cols) / 2, y: (height - scale * this.field.rows) / 2 };
    this.draw();
  }

  zoom(factor, cx = this.canvas.width / 2, cy = this.canvas.height / 2) {
    const v = this.view;
    const scale = Math.min(Math.max(v.scale * factor, 0.2), 200);
    v.x = cx - (cx - v.x) * (scale / v.scale);
    v.y = cy - (cy - v.y) * (scale / v.scale);
    v.scale = scale;
    this.draw();
  }

  /** Canvas pixel of a cell's centre (also used by the browser tests). */
  cellCenter(r, c) {
    const v = this.view;
    return [v.x + (c + 0.5) * v.scale, v.y + (r + 0.5) * v.scale];
  }

  cellAt(px, py) {
    const v = this.view;
    const c = Math.floor((px - v.x) / v.scale), r = Math.floor((py - v.y) / v.scale);
    if (!this.field || r < 0 || c < 0 || r >= this.field.rows || c >= this.field.cols) return null;
    return [r, c];
  }

  _resize() {
    const rect = this.canvas.getBoundingClientRect();
    const w = Math.max(Math.round(rect.width), 100), h = Math.max(Math.round(rect.height), 100);
    if (w !== this.canvas.width || h !== this.canvas.height) {
      this.canvas.width = w;
      this.canvas.height = h;
      this.fit();
    }
  }

  _pointer(event) {
    const rect = this.canvas.getBoundingClientRect();
    return [(event.clientX - rect.left) * (this.canvas.width / rect.width),
            (event.clientY - rect.top) * (this.canvas.height / rect.height)];
  }

  _bind() {
    const c = this.canvas;
    c.addEventListener("wheel", (e) => {
      e.preventDefault();
      const [x, y] = this._pointer(e);
      this.zoom(e.deltaY < 0 ? 1.2 : 1 / 1.2, x, y);
    }, { passive: false });
    c.addEventListener("pointerdown", (e) => {
      this._drag = { start: this._pointer(e), view: { ...this.view }, moved: false };
      c.setPointerCapture(e.pointerId);
    });
    c.addEventListener("pointermove", (e) => {
      const [x, y] = this._pointer(e);
      if (this._drag) {
        const dx = x - this._drag.start[0], dy = y - this._drag.start[1];
        if (Math.abs(dx) + Math.abs(dy) > 4) this._drag.moved = true;
        if (this._drag.moved) {
          this.view.x = this._drag.view.x + dx;
          this.view.y = this._drag.view.y + dy;
          this.draw();
        }
      }
      this.onHover(this.cellAt(x, y));
    });
    c.addEventListener("pointerup", (e) => {
      const drag = this._drag;
      this._drag = null;
      if (drag && !drag.moved) {
        const cell = this.cellAt(...this._pointer(e));
        if (cell) this.onClick(cell);
      }
    });
    c.addEventListener("keydown", (e) => {
      const step = 40;
      const moves = { ArrowLeft: [step, 0], ArrowRight: [-step, 0], ArrowUp: [0, step], ArrowDown: [0, -step] };
      if (moves[e.key]) {
        this.view.x += moves[e.key][0];
        this.view.y += moves[e.key][1];
        this.draw();
        e.preventDefault();
      } else if (e.key === "+" || e.key === "=") this.zoom(1.25);
      else if (e.key === "-") this.zoom(0.8);
    });
  }

  /** A layer as one pixel a cell, painted once and scaled on every draw (500x500 stays fast). */
  overlay(values, rgba) {
    if (!values) return null;
    const rows = values.length, cols = values[0].length;
    const image = new ImageData(cols, rows);
    for (let r = 0; r < rows; r++) {
      for (let c = 0; c < cols; c++) {
        if (values[r][c] > 0) image.data.set(rgba(values[r][c]), 4 * (r * cols + c));
      }
    }
    const off = document.createElement("canvas");
    off.width = cols;
    off.height = rows;
    off.getContext("2d").putImageData(image, 0, 0);
    return off;
  }

  setLayer(name, values) {
    this.layers[name] = values;
    const scaled = name === "water" || name === "given";
    const max = scaled && values ? Math.max(...values.flat(), 1e-9) : 1;
    const paint = {
      drought: (d) => [Math.round(200 * d + 40), Math.round(90 * (1 - d) + 40), 30, Math.round(255 * (0.25 + 0.45 * d))],
      visits: (n) => [255, 200, 0, Math.round(255 * Math.min(0.25 + 0.2 * n, 0.8))],
      // Not the pond's blue: watered crop must not read as water.
      water: (w) => [120, 20, Math.round(140 + 60 * (w / max)), Math.round(255 * (0.3 + 0.6 * (w / max)))],
      given: (w) => [0, 150, 140, Math.round(255 * (0.3 + 0.65 * (w / max)))],
      balance: (d) => [Math.round(120 + 60 * d), Math.round(110 - 60 * d), 20, Math.round(255 * (0.2 + 0.6 * Math.min(d, 1)))],
      today: (k) => [[0, 190, 255, 210], [20, 20, 20, 190], [255, 140, 0, 210]][k - 1],
    }[name];
    this.overlays = { ...this.overlays, [name]: this.overlay(values, paint) };
    this.draw();
  }

  draw() {
    this.onDraw?.(); // the basemap, when shown, follows what is drawn here
    const { ctx, canvas } = this;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#eceeed";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (!this.field) return;
    const v = this.view, L = this.layers;
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(this.terrain, v.x, v.y, this.field.cols * v.scale, this.field.rows * v.scale);
    for (const name of ["drought", "balance", "visits", "water", "given", "today"]) {
      const off = this.overlays?.[name];
      if (this.show[name] && off) ctx.drawImage(off, v.x, v.y, this.field.cols * v.scale, this.field.rows * v.scale);
    }
    if (v.scale >= 8) {
      ctx.strokeStyle = "rgba(0,0,0,0.08)";
      ctx.lineWidth = 1;
      ctx.beginPath();
      for (let r = 0; r <= this.field.rows; r++) { ctx.moveTo(v.x, v.y + r * v.scale); ctx.lineTo(v.x + this.field.cols * v.scale, v.y + r * v.scale); }
      for (let c = 0; c <= this.field.cols; c++) { ctx.moveTo(v.x + c * v.scale, v.y); ctx.lineTo(v.x + c * v.scale, v.y + this.field.rows * v.scale); }
      ctx.stroke();
    }
    // Under the routes: where the drive leaves the route (refill trips, turns) shows.
    if (L.drive) this._drawDrive(L.drive);
    // Every round's route; the selected one (first in the list) last, on top and thickest.
    [...L.routes].reverse().forEach((route, j) => {
      const k = L.routes.length - 1 - j;
      ctx.strokeStyle = ROUTE_COLOURS[k % ROUTE_COLOURS.length];
      ctx.lineWidth = Math.max(k === 0 ? 2 : 1, v.scale * (k === 0 ? 0.35 : 0.15));
      ctx.lineJoin = "round";
      ctx.beginPath();
      route.forEach(([r, c], i) => {
        const [x, y] = this.cellCenter(r, c);
        if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
      });
      ctx.stroke();
    });
    if (this.show.sensors) {
      for (const s of L.sensors) {
        const [x, y] = this.cellCenter(s.row, s.col);
        ctx.fillStyle = "#111";
        ctx.beginPath(); ctx.arc(x, y, Math.max(3, v.scale * 0.25), 0, 2 * Math.PI); ctx.fill();
      }
    }
    // Start and target: a white disc ringed in black with its letter, seen on any terrain.
    for (const [key, letter] of [["start", "S"], ["target", "T"]]) {
      const m = this.marks[key];
      if (!m) continue;
      const [x, y] = this.cellCenter(m[0], m[1]);
      const radius = Math.max(7, v.scale * 0.45);
      ctx.fillStyle = "#fff";
      ctx.strokeStyle = "#111";
      ctx.lineWidth = Math.max(2, radius * 0.25);
      ctx.beginPath(); ctx.arc(x, y, radius, 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
      ctx.fillStyle = "#111";
      ctx.font = `bold ${Math.round(radius * 1.2)}px sans-serif`;
      ctx.textAlign = "center";
      ctx.textBaseline = "middle";
      ctx.fillText(letter, x, y + radius * 0.05);
    }
    this._drawRover(L.rover);
  }

  /**
   * The round as the rover drives it (`drive.track`, grid cells from the corner): the
   * refill trips off the route included, dashed so the route stays readable under it,
   * and an R where it stands to refill.
   */
  _drawDrive({ track, refills }) {
    const { ctx } = this, v = this.view;
    const at = ({ row, col }) => [v.x + col * v.scale, v.y + row * v.scale];
    ctx.save();
    ctx.lineJoin = "round";
    for (const [colour, width, dash] of [["#fff", 3, []], ["#111", 1.5, [6, 4]]]) {
      ctx.strokeStyle = colour;
      ctx.lineWidth = Math.max(width, v.scale * width / 16);
      ctx.setLineDash(dash);
      ctx.beginPath();
      track.forEach((p, i) => (i === 0 ? ctx.moveTo(...at(p)) : ctx.lineTo(...at(p))));
      ctx.stroke();
    }
    ctx.setLineDash([]);
    const size = Math.max(12, v.scale * 0.7);
    ctx.font = `bold ${Math.round(size * 0.75)}px sans-serif`;
    ctx.textAlign = "center";
    ctx.textBaseline = "middle";
    for (const p of refills) {
      const [x, y] = at(p);
      ctx.fillStyle = "#fff";
      ctx.strokeStyle = "#111";
      ctx.lineWidth = 2;
      ctx.fillRect(x - size / 2, y - size / 2, size, size);
      ctx.strokeRect(x - size / 2, y - size / 2, size, size);
      ctx.fillStyle = "#111";
      ctx.fillText("R", x, y + 1);
    }
    ctx.restore();
  }

  _drawRover(rover) {
    if (!rover) return;
    const { ctx } = this, v = this.view;
    const [x, y] = this.cellCenter(rover.row - 0.5, rover.col - 0.5);
    const size = Math.max(7, v.scale * 0.6), h = (rover.heading || 0) * Math.PI / 180;
    ctx.save();
    ctx.translate(x, y);
    ctx.rotate(h);
    ctx.fillStyle = "#111";
    ctx.strokeStyle = "#ffeb3b";
    ctx.lineWidth = 2;
    ctx.beginPath(); ctx.moveTo(0, -size); ctx.lineTo(size * 0.7, size); ctx.lineTo(-size * 0.7, size); ctx.closePath();
    ctx.fill(); ctx.stroke();
    ctx.restore();
  }
}
