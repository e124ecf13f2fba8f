// The page's one store: what is selected, a ticket per kind of answer, and page events.

export const $ = (id) => document.getElementById(id);

export const state = {
  field: null, plans: [], plan: null, round: 1, drought: null, balance: null, readings: [],
  pickNext: "start", rover: {}, mission: null, wasRecording: false,
};

/** A time as the page shows every time: "2026-06-01 10:00 UTC", local, with its zone. */
const TIME = new Intl.DateTimeFormat("en-GB", {
  year: "numeric", month: "2-digit", day: "2-digit", hour: "2-digit", minute: "2-digit",
  hourCycle: "h23", timeZoneName: "short",
});
export function when(iso) {
  const p = Object.fromEntries(TIME.formatToParts(new Date(iso)).map((x) => [x.type, x.value]));
  return `${p.year}-${p.month}-${p.day} ${p.hour}:${p.minute} ${p.timeZoneName}`;
}

/** What a drive will take, as the page says it everywhere: "45 m, about 1 min, 32.3 litres". */
export function driveText(metres, seconds, litres) {
  return `${metres.toFixed(0)} m, about ${Math.max(1, Math.round(seconds / 60))} min, ${litres.toFixed(1)} litres`;
}

/** The states a job or campaign ends in: a progress event may carry one before "end" does. */
export const ENDED = new Set(["done", "complete", "failed", "cancelled", "interrupted"]);

/**
 * A ticket for an answer: `const wanted = ask("plans")` before a request, and after it
 * `if (!wanted()) return;`. A newer request of the same kind (another field selected,
 * another plan chosen) makes older answers stale, so they never paint over newer ones.
 */
const asked = {};
export function ask(kind) {
  const n = (asked[kind] = (asked[kind] ?? 0) + 1);
  return () => asked[kind] === n;
}

/**
 * Page events, so panels need not import each other: "field" (a field was selected),
 * "plan-finished" (a plan's job ended: its id), "cruise" (a cruise was recorded),
 * "round" (another plan or round is shown), "readings" (readings were uploaded).
 * `emit` resolves when every listener has.
 */
const listeners = {};
export function on(name, listener) {
  (listeners[name] ??= []).push(listener);
}
export function emit(name, ...args) {
  return Promise.all((listeners[name] ?? []).map((listener) => listener(...args)));
}
