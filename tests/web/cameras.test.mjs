// The cameras view's grid of live pictures, in headless Chromium against the real campos binary
// serving its demo site, with an API token (so that every live MJPEG carries it as ?token=):
// each camera's thumbnail shows and its picture changes; at most 4 stream at once (a browser has
// 6 connections to a server), the others show refreshed snapshots, and the dashboard's own
// requests still get through; a click enlarges one; a camera without frames shows a placeholder
// and is not asked for its stream; leaving the view closes the streams on the server.
// Screenshots go to CAMPOS_WEB_ARTIFACTS.
import path from "node:path";
import { describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, openPage, rest, until, useCampos } from "./support.mjs";

const TOKEN = "grid-t0ken";

// A small fingerprint of what an <img> shows now (drawn on a canvas), to see a frame change.
function pictureSignature(img) {
  const c = document.createElement("canvas");
  c.width = 96;
  c.height = 72;
  const g = c.getContext("2d");
  g.drawImage(img, 0, 0, c.width, c.height);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let h = 0;
  for (let i = 0; i < d.length; i++) h = (Math.imul(h, 31) + d[i]) >>> 0;
  return h;
}

// The requests and log lines of the live MJPEG.
const liveRequests = (log) => log.split("\n").filter((l) => l.includes('"http_request"') && l.includes("live.mjpeg") && l.includes('"streamed":true'));
const liveClosed = (log) => log.split("\n").filter((l) => l.includes('"mjpeg_closed"'));

describe("cameras view: live pictures", () => {
  let log = "";  // the server's log from its start on (support's log() stops at "listening")
  const fx = useCampos("campos-web-cameras-", ["--demo", "true", "--demo-video", "none", "--workers", "2", "--api-token", TOKEN], ({ server }) => {
    log = server.log();
    server.child.stdout.on("data", (chunk) => { log += chunk.toString(); });
    server.child.stderr.on("data", (chunk) => { log += chunk.toString(); });
  });

  test("every camera's live thumbnail shows and changes; one enlarges; the streams close after", async () => {
    // A camera that never gives a frame (nothing listens on port 9): a placeholder, no stream.
    const nowhere = await rest(fx.server, "POST", "/api/v1/cameras", { name: "Nowhere", url: "rtsp://127.0.0.1:9/none" }, TOKEN);
    assert.equal(nowhere.status, 201);
    // One more than the page streams at once: its thumbnail is the snapshot, refreshed.
    const extra = await rest(fx.server, "POST", "/api/v1/cameras", { name: "Gate (extra)", url: "sim://demo?camera=cam2" }, TOKEN);
    assert.equal(extra.status, 201);
    const cameras = (await rest(fx.server, "GET", "/api/v1/cameras", undefined, TOKEN)).json.cameras;
    const live = cameras.filter((c) => c.id !== nowhere.json.id);
    assert.ok(live.length >= 5, `the demo's cameras and the extra one (${cameras.length})`);

    // The dashboard knows the token, as after a user typed it once.
    const seen = await openPage(fx.browser, `${fx.server.url}/#/cameras`, { token: TOKEN });
    const { page, context } = seen;
    // What the server was asked for a camera's live picture (its log, with the token redacted).
    const askedOf = (id) => log.split("\n").filter((l) => l.includes('"http_request"') && l.includes(`/cameras/${id}/live.mjpeg`));

    await until("a tile per camera", async () => (await page.locator("#camera-grid .camera-tile").count()) === cameras.length, 30000);
    for (const c of live) {
      const img = page.locator(`#camera-grid .camera-tile[data-camera-id="${c.id}"] img`);
      await img.and(page.locator('[data-loaded="true"]')).waitFor({ timeout: 90000 });
      const size = await img.evaluate((el) => [el.naturalWidth, el.naturalHeight]);
      assert.ok(size[0] > 0 && size[1] > 0, `camera ${c.name}: a picture of ${size}`);
      // A new frame replaces it: the people walk.
      const first = await img.evaluate(pictureSignature);
      await until(`camera ${c.name}'s picture to change`, async () => (await img.evaluate(pictureSignature)) !== first, 60000, 300);
    }
    // At most 4 stream, each asked with the token in the query (an <img> sends no header) at the
    // grid's rate; the others show snapshots. The dashboard's own requests get a connection.
    const modes = await page.locator("#camera-grid img[data-mode]").evaluateAll((els) => els.map((e) => [Number(e.closest("[data-camera-id]").dataset.cameraId), e.dataset.mode, e.getAttribute("src")]));
    const streamed = modes.filter(([, mode]) => mode === "stream");
    assert.equal(streamed.length, 4, JSON.stringify(modes));
    assert.equal(modes.filter(([, mode]) => mode === "snapshot").length, live.length - 4, JSON.stringify(modes));
    for (const [id, , src] of streamed) {
      assert.equal(src, `/api/v1/cameras/${id}/live.mjpeg?fps=2&overlay=true&token=${TOKEN}`);
      assert.ok(askedOf(id).some((l) => l.includes('"status":200') && l.includes("token=redacted")), `camera ${id} was streamed`);
    }
    // Reads need the token too (ServeRolesTest tries each without): the dashboard's header has it.
    assert.equal(await page.evaluate(async (t) => (await fetch("/api/v1/cameras", { headers: { Authorization: `Bearer ${t}` } })).status, TOKEN), 200);
    // The server never logs the token.
    assert.ok(!log.includes(TOKEN), "the token is not in the log");
    assert.ok(liveRequests(log).some((l) => l.includes("token=redacted")));

    // The camera without frames: a placeholder saying why, and its stream never asked for.
    const placeholder = page.locator(`#camera-grid .camera-tile[data-camera-id="${nowhere.json.id}"] .live-placeholder`);
    assert.match(await placeholder.textContent(), /no picture/);
    assert.equal(await page.locator(`#camera-grid .camera-tile[data-camera-id="${nowhere.json.id}"] img`).getAttribute("src"), null);
    assert.deepEqual(askedOf(nowhere.json.id), []);
    await page.locator("#camera-grid").screenshot({ path: path.join(artifacts, "cameras-grid.png") });

    // A click enlarges a camera, at the higher rate.
    const pick = live[0];
    await page.click(`#camera-grid .camera-tile[data-camera-id="${pick.id}"]`);
    await page.waitForSelector(`#live-view-card[data-camera-id="${pick.id}"]`);
    await page.waitForSelector('#live-view-image[data-loaded="true"]', { timeout: 60000 });
    const big = await page.locator("#live-view-image").evaluate((el) => [el.naturalWidth, el.naturalHeight, el.getBoundingClientRect().width]);
    assert.ok(big[0] > 0 && big[2] > 300, `the enlarged picture: ${big}`);
    assert.match(await page.locator("#live-view-image").getAttribute("src"), /fps=10&overlay=true&token=/);
    // Still 4 streams: the enlarged camera's thumbnail gave up its slot.
    await until("the thumbnail to yield", async () => (await page.locator('img[data-mode="stream"]').count()) === 4, 10000);
    assert.equal(await page.locator(`#camera-grid .camera-tile[data-camera-id="${pick.id}"] img`).getAttribute("data-mode"), "snapshot");
    // Reads need the token too (ServeRolesTest tries each without): the dashboard's header has it.
    assert.equal(await page.evaluate(async (t) => (await fetch("/api/v1/cameras", { headers: { Authorization: `Bearer ${t}` } })).status, TOKEN), 200);
    await page.screenshot({ path: path.join(artifacts, "cameras-live.png"), fullPage: true });
    // Still nothing asked of the camera without frames, after several status rounds.
    assert.deepEqual(askedOf(nowhere.json.id), []);

    // Leaving the view ends every stream it opened: the server logs each closed.
    const opened = liveRequests(log).length;
    await page.goto(`${fx.server.url}/#/history`);
    await until("the server to close every live stream", () => liveClosed(log).length >= opened, 30000);
    assertClean(seen);
    await context.close();
  });
});
