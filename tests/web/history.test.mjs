// The history view at any window (issue 19 item 2) in headless Chromium against the real campos
// binary serving its demo site: the window comes from the bulk query (GET /api/v1/tracks/points)
// and its tracks are drawn; the occupancy heatmap toggles on and shows cells, and off; and a 429
// of the server's rate limit is waited out (Retry-After) and the load still completes.
// Screenshots go to CAMPOS_WEB_ARTIFACTS (history-window.png, history-heatmap.png,
// history-retry.png, history-retried.png).
import path from "node:path";
import { describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, openPage as open, rest, until, useCampos } from "./support.mjs";

// The limit the 429 test drains: 4 requests a second sustained, 60 at once (enough for the
// page's own start: the dashboard's files, the stream, the cameras and the site).
const RATE = 4, BURST = 60;

// Pixels of the view's line canvas that are not transparent: the faint lines are drawn there.
const inkedPixels = (page) => page.evaluate(() => {
  let n = 0;
  for (const c of document.querySelectorAll("#history-map canvas.history-lines")) {
    const ctx = c.getContext("2d");
    if (!ctx || c.width === 0 || c.height === 0) continue;
    const data = ctx.getImageData(0, 0, c.width, c.height).data;
    for (let i = 3; i < data.length; i += 4) if (data[i] > 0) n++;
  }
  return n;
});

describe("history", () => {
  const fx = useCampos("campos-web-history-", ["--demo", "true", "--demo-video", "none", "--workers", "2",
    "--rate-limit", String(RATE), "--rate-burst", String(BURST)], async ({ server }) => {
    // Stored tracks to look at: a handful with some length.
    await until("stored tracks", async () => {
      const r = await rest(server, "GET", "/api/v1/tracks?limit=1000");
      return r.status === 200 && r.json.tracks.filter((t) => t.point_count >= 10).length >= 5;
    }, 180000, 2000);
  });

  const openPage = (hash) => open(fx.browser, `${fx.server.url}/${hash}`);
  // Waits for the load to finish; the summary's data.
  const loaded = async (page) => {
    await until("the window loaded", async () => (await page.locator("#history-summary").getAttribute("data-state")) === "done", 60000);
    return page.locator("#history-summary").evaluate((el) => ({ ...el.dataset }));
  };

  test("a window loads in one bulk query, its tracks are drawn, and the heatmap toggles", async () => {
    const { page, context, ...seen } = await openPage("#/history");
    const requests = [];
    page.on("request", (r) => { if (r.url().includes("/api/v1/tracks")) requests.push(new URL(r.url()).pathname); });
    await page.click("#history-load");
    const d = await loaded(page);
    assert.ok(Number(d.tracks) >= 5, `tracks loaded: ${JSON.stringify(d)}`);
    assert.ok(Number(d.points) >= Number(d.tracks), "every track has points");
    assert.ok(Number(d.firstPaintMs) > 0 && Number(d.loadedMs) >= Number(d.firstPaintMs), `paint times: ${JSON.stringify(d)}`);
    // One path for the load: the bulk points, never one request per track.
    assert.ok(requests.length >= 1 && requests.every((p) => p === "/api/v1/tracks/points"), `requests: ${JSON.stringify(requests)}`);

    // The same window by REST: the tracks the view counts are the ones the server answers.
    const body = (await rest(fx.server, "GET", `/api/v1/tracks/points?from=${d.from}&to=${d.to}&limit=100000`)).json;
    assert.equal(body.next_cursor, null);
    assert.equal(body.step_ms, Number(d.step));
    assert.ok(body.tracks.length >= Number(d.tracks), `${body.tracks.length} tracks by REST, ${d.tracks} in the view`);

    // The lines are on the map's canvas.
    await until("the tracks drawn", async () => (await inkedPixels(page)) > 200, 10000);
    const listed = await page.locator("#history-tracks li[data-track-id]").count();
    assert.ok(listed >= 5, `${listed} tracks listed`);
    await page.screenshot({ path: path.join(artifacts, "history-window.png") });

    // The heatmap: on, it is an image over the map with cells and a legend; off, it is gone.
    await page.check("#history-heatmap");
    await until("heatmap cells", async () => Number(await page.locator("#history-heatmap").getAttribute("data-cells")) > 0, 10000);
    const cells = Number(await page.locator("#history-heatmap").getAttribute("data-cells"));
    const maxSeconds = Number(await page.locator("#history-heatmap").getAttribute("data-max-seconds"));
    assert.ok(cells >= 10 && maxSeconds > 0, `heatmap: ${cells} cells, up to ${maxSeconds} s`);
    await until("the heatmap image", () => page.locator("img.history-heat").evaluate((img) => img.complete && img.naturalWidth > 0), 10000);
    assert.ok(await page.locator("#history-heatmap-legend").isVisible());
    assert.match(await page.locator("#history-heatmap-legend").textContent(), /0\.5 m cell/);
    await page.screenshot({ path: path.join(artifacts, "history-heatmap.png") });
    await page.uncheck("#history-heatmap");
    assert.equal(await page.locator("img.history-heat").count(), 0);
    assert.ok(await page.locator("#history-heatmap-legend").isHidden());
    assertClean(seen);
    await context.close();
  });

  test("a 429 from the server's rate limit is retried after Retry-After and the load completes", async () => {
    const { page, context, ...seen } = await openPage("#/history");
    await page.waitForSelector("#history-load");
    await page.waitForTimeout(1500);  // the page's own start is done
    // Keep this client's bucket empty (the test and the browser are one address) until the bulk
    // query has met a 429; then the bucket refills at RATE a second and the retry goes through.
    let draining = true, shot = false, refusedOnce = false;
    const drainLoop = async () => {
      while (draining) {
        const r = await fetch(`${fx.server.url}/healthz`);
        await r.arrayBuffer();
        if (r.status === 429) refusedOnce = true;
      }
    };
    const drain = Promise.all([drainLoop(), drainLoop()]);  // two, so a token waits less
    page.on("response", async (r) => {
      if (r.status() === 429 && r.url().includes("/api/v1/tracks/points") && !shot) {
        draining = false;
        shot = true;
        // The wait is shown where the progress is.
        await until("the retry shown", async () => /retrying in \d+ s/.test(await page.locator("#history-progress").textContent()), 5000, 50).catch(() => {});
        await page.screenshot({ path: path.join(artifacts, "history-retry.png") });
      }
    });
    await until("the bucket empty", () => refusedOnce, 20000, 20);
    // The page's query races the drain for each token the bucket regains (one every 1/RATE s) and
    // wins when it comes between a refill and the drain's next request: rarely, but more often on a
    // loaded machine. A load that met no 429 is done again, until one meets it.
    let d;
    for (let attempt = 1; attempt <= 5 && !shot; attempt++) {
      await page.click("#history-load");
      d = await loaded(page);
    }
    assert.ok(Number(d.tracks) > 0, `loaded after the retry: ${JSON.stringify(d)}`);
    const retries = await page.evaluate(() => window.campos.api.retries);
    assert.ok(retries >= 1, `retries: ${retries}`);
    assert.ok(shot, "the bulk query met a 429");
    draining = false;
    await drain;
    assert.equal(await page.locator("#history-error").isHidden(), true);
    await page.screenshot({ path: path.join(artifacts, "history-retried.png") });
    assertClean(seen, [{ method: "GET", path: "/api/v1/tracks/points", status: 429 }]);
    await context.close();
  });
});
