// The history view at any window (issue 19 item 2): how long the last hour and the last day take
// to load, end to end, on a real `campos serve` over a real SQLite file at the demo's density.
//
// For each window (1 h, 24 h): bench/history_fill writes the file through the server's own track
// writer (the demo's measured density: 6474 tracks and 234500 points an hour), then the real
// server serves it and, `runs` times each:
//   (a) REST, the bulk query: every page of GET /api/v1/tracks/points?from&to (default decimation,
//       pages of 20000 points), fetched and parsed one after the other; time to the first page and
//       to the last. Baseline, measured in the same run on the 1 h file: the old path of the
//       dashboard (the track list, then GET /api/v1/tracks/{id} for every track, 6 at a time, with
//       the rate limit off: with it on, the old path fails with 429).
//   (b) the dashboard in headless Chromium: #/history/<from>/<to>, which loads at once; the
//       view's own times from the load's start to the first page painted (data-first-paint-ms,
//       after a requestAnimationFrame) and to every page painted (data-loaded-ms), and from the
//       navigation to the same two moments as seen from outside.
// Medians over the runs, as a markdown table.
// CAMPOS_HISTORY_DB=<a database of a real demo run> adds a row for its last hour (the file is
// copied first; the window ends at its last stored point).
//   node bench/history_bench.mjs [runs=5] [hours=1,24]   (CAMPOS_BIN, CAMPOS_HISTORY_FILL)
import { execFileSync } from "node:child_process";
import { copyFileSync, mkdtempSync, rmSync } from "node:fs";
import os from "node:os";
import path from "node:path";
import { bin, launchBrowser, repo, startCampos, stopCampos } from "../tests/web/support.mjs";

const runs = Number(process.argv[2] ?? 5);
const hoursList = (process.argv[3] ?? "1,24").split(",").map(Number);
const fill = process.env.CAMPOS_HISTORY_FILL ?? path.join(path.dirname(bin), "bench/history_fill");

const median = (v) => {
  const s = [...v].sort((a, b) => a - b);
  const n = s.length;
  return n === 0 ? NaN : n % 2 ? s[(n - 1) / 2] : (s[n / 2 - 1] + s[n / 2]) / 2;
};
const ms = (v) => `${Math.round(v)} ms`;

// Every page of the bulk query; ms to the first page and to the end, tracks and points.
async function bulk(url, from, to) {
  const t0 = performance.now();
  let next = null, first = NaN, points = 0, pages = 0;
  const ids = new Set();
  do {
    let p = `${url}/api/v1/tracks/points?from=${from}&to=${to}`;
    if (next) p += `&cursor=${encodeURIComponent(next)}`;
    const res = await fetch(p);
    if (!res.ok) throw new Error(`${p}: ${res.status} ${await res.text()}`);
    const page = await res.json();
    if (pages++ === 0) first = performance.now() - t0;
    points += page.points;
    for (const t of page.tracks) ids.add(t.id);
    next = page.next_cursor;
  } while (next);
  return { first, total: performance.now() - t0, tracks: ids.size, points, pages };
}

// The old dashboard's path: list every track, then one request per track, 6 in flight.
async function perTrack(url, from, to) {
  const t0 = performance.now();
  const tracks = [];
  let next = null;
  do {
    let p = `${url}/api/v1/tracks?from=${from}&to=${to}&limit=1000`;
    if (next) p += `&cursor=${encodeURIComponent(next)}`;
    const page = await (await fetch(p)).json();
    tracks.push(...page.tracks);
    next = page.next_cursor;
  } while (next);
  let i = 0, points = 0;
  const worker = async () => {
    while (i < tracks.length) {
      const t = tracks[i++];
      const res = await fetch(`${url}/api/v1/tracks/${t.id}?from=${from}&to=${to}&max_points=20000`);
      if (!res.ok) throw new Error(`track ${t.id}: ${res.status}`);
      points += (await res.json()).points.length;
    }
  };
  await Promise.all(Array.from({ length: 6 }, worker));
  return { total: performance.now() - t0, tracks: tracks.length, points };
}

// The history view in Chromium, loading the window at once.
async function dashboard(browser, url, from, to) {
  const context = await browser.newContext({ viewport: { width: 1400, height: 900 } });
  const page = await context.newPage();
  const errors = [];
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  const t0 = performance.now();
  await page.goto(`${url}/#/history/${from}/${to}`);
  await page.waitForFunction(() => document.querySelector("#history-summary")?.dataset.firstPaintMs, null, { timeout: 600000, polling: "raf" });
  const outFirst = performance.now() - t0;
  await page.waitForFunction(() => document.querySelector("#history-summary")?.dataset.state === "done" &&
    document.querySelector("#history-summary")?.dataset.loadedMs, null, { timeout: 600000, polling: 100 });
  const outLoaded = performance.now() - t0;
  const d = await page.locator("#history-summary").evaluate((el) => ({ ...el.dataset }));
  await context.close();
  if (errors.length) throw new Error(`console errors: ${errors.join("; ")}`);
  return { first: Number(d.firstPaintMs), loaded: Number(d.loadedMs), outFirst, outLoaded, tracks: Number(d.tracks), points: Number(d.points), step: Number(d.step) };
}

const rows = [];
const browser = await launchBrowser();
try {
  const cases = hoursList.map((hours) => ({ hours, real: null }));
  if (process.env.CAMPOS_HISTORY_DB) cases.push({ hours: 1, real: process.env.CAMPOS_HISTORY_DB });
  for (const { hours, real } of cases) {
    const dir = mkdtempSync(path.join(os.tmpdir(), "campos-history-bench-"));
    try {
      const t = performance.now();
      const db = path.join(dir, "campos.db");
      let filled;
      if (real) {
        copyFileSync(real, db);
        const q = (sql) => execFileSync("sqlite3", [db, sql], { encoding: "utf8" }).trim();
        const to = Number(q("SELECT max(last_ms) FROM tracks"));
        filled = { hours, from_ms: to - hours * 3_600_000, to_ms: to, tracks: Number(q("SELECT count(*) FROM tracks")),
          points: Number(q("SELECT count(*) FROM track_points")), label: "real demo run" };
      } else {
        filled = JSON.parse(execFileSync(fill, [db, String(hours)], { encoding: "utf8" }));
        filled.label = "history_fill";
      }
      console.error(`${filled.label} ${hours} h: ${filled.tracks} tracks, ${filled.points} points in ${ms(performance.now() - t)}`);
      const server = await startCampos(["--rate-limit", "0"], dir);
      try {
        const { from_ms: from, to_ms: to } = filled;
        const b = [], o = [], d = [];
        for (let r = 0; r < runs; r++) {
          b.push(await bulk(server.url, from, to));
          if (hours <= 1) o.push(await perTrack(server.url, from, to));
          d.push(await dashboard(browser, server.url, from, to));
          console.error(`${hours} h run ${r + 1}: bulk ${ms(b.at(-1).total)}` + (o.length ? `, per-track ${ms(o.at(-1).total)}` : "") +
            `, dashboard first paint ${ms(d.at(-1).first)}, loaded ${ms(d.at(-1).loaded)}`);
        }
        rows.push({ hours, filled, b, o, d });
      } finally {
        await stopCampos(server);
      }
    } finally {
      rmSync(dir, { recursive: true, force: true });
    }
  }
} finally {
  await browser.close();
}

console.log(`machine: ${os.cpus().length} cores, ${os.cpus()[0]?.model ?? "?"}; load average ${os.loadavg().map((v) => v.toFixed(1)).join(" ")}; ${runs} runs, medians`);
console.log("");
console.log("| window | database: stored tracks / points | step | answered points | REST bulk: first page / all | REST per track (old path) | ratio | dashboard: first paint / loaded (from Load) | (from navigation) |");
console.log("|---|---|---|---|---|---|---|---|---|");
for (const { hours, filled, b, o, d } of rows) {
  const bulkTotal = median(b.map((x) => x.total));
  const old = o.length ? median(o.map((x) => x.total)) : NaN;
  console.log(`| ${hours} h | ${filled.label}: ${filled.tracks} / ${filled.points} | ${d[0].step} ms | ${b[0].points} in ${b[0].pages} pages | ` +
    `${ms(median(b.map((x) => x.first)))} / ${ms(bulkTotal)} | ${o.length ? `${ms(old)} (${o[0].tracks} requests + list)` : "not run"} | ` +
    `${o.length ? `${(old / bulkTotal).toFixed(1)}x` : "-"} | ${ms(median(d.map((x) => x.first)))} / ${ms(median(d.map((x) => x.loaded)))} | ` +
    `${ms(median(d.map((x) => x.outFirst)))} / ${ms(median(d.map((x) => x.outLoaded)))} |`);
}
void repo;
