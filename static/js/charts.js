// Charts with uPlot (vendored, no build step).
import uPlot from "/vendor/uplot/uPlot.esm.js";

const charts = new Map();

function place(element, options, data) {
  charts.get(element)?.destroy();
  element.textContent = "";
  const width = Math.max(element.clientWidth || 320, 240);
  // A legend that names its series before any hover (uPlot's live legend shows "--").
  const chart = new uPlot({ width, height: 180, legend: { live: false }, ...options }, data, element);
  charts.set(element, chart);
  return chart;
}

/**
 * Best-so-far and mean path length per iteration (the paper's Fig. 4). Each has its own
 * axis: the ants' mean starts far above the best, and one range would flatten the best.
 */
export function convergenceChart(element, curve) {
  const x = curve.map((p) => p.iteration);
  const best = curve.map((p) => p.best);
  const mean = curve.map((p) => p.mean);
  return place(element, {
    title: "Convergence (route length, cells)",
    scales: { x: { time: false }, best: { auto: true }, mean: { auto: true } },
    axes: [
      { label: "iteration" },
      { scale: "best", label: "best route so far", stroke: "#d6139b" },
      { scale: "mean", label: "mean of the ants", side: 1, stroke: "#1f7a46", grid: { show: false } },
    ],
    series: [{ label: "iteration" }, { label: "best so far", scale: "best", stroke: "#d6139b", width: 2 },
             { label: "mean of the ants", scale: "mean", stroke: "#1f7a46" }],
  }, [x, best, mean]);
}

/** Drought index over time for each sensor. */
export function sensorChart(element, readings) {
  const sensors = [...new Set(readings.map((r) => r.sensor_id))].slice(0, 6);
  const times = [...new Set(readings.map((r) => Date.parse(r.measured_at) / 1000))].sort((a, b) => a - b);
  const index = new Map(times.map((t, i) => [t, i]));
  const columns = sensors.map(() => times.map(() => null));
  for (const r of readings) {
    const s = sensors.indexOf(r.sensor_id);
    if (s >= 0) columns[s][index.get(Date.parse(r.measured_at) / 1000)] = r.drought;
  }
  const colours = ["#b3261e", "#1f7a46", "#1e5bb3", "#8b4513", "#6a0dad", "#008b8b"];
  return place(element, {
    title: "Drought index per sensor",
    scales: { y: { range: [0, 1] } },
    axes: [{ label: "time (local)" }, { label: "drought (0 wet, 1 dry)" }],
    series: [{}, ...sensors.map((s, k) => ({ label: s, stroke: colours[k], spanGaps: true }))],
  }, [times, ...columns]);
}

/** One series per algorithm of a simulated season: `key` of each day. */
export function seasonChart(element, runs, key, title, names) {
  const colours = {
    day: "#1a7f37", bayes: "#d6139b", classic: "#1e5bb3", uniform: "#8b4513", full: "#c9a227", none: "#555555",
    oracle: "#7a7a7a",
  };
  const days = runs[0].days.map((d) => d.day);
  return place(element, {
    title: `${title} a day`,
    scales: { x: { time: false } },
    axes: [{ label: "day" }, { label: title.toLowerCase() }],
    series: [{ label: "day" }, ...runs.map((r) => ({ label: names[r.algorithm], stroke: colours[r.algorithm], width: 2 }))],
  }, [days, ...runs.map((r) => r.days.map((d) => d[key]))]);
}
