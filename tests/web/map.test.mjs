// The live map as a new operator first sees it, in headless Chromium against the real demo (its
// four simulated cameras and the real PETS 2009 View_001 video, fetched from Debian's opencv-doc
// by scripts/fetch-vtest): the PETS camera's people on the map, the site outlined over the
// simulator's plan and fitted, footprints of each camera's useful ground that can be hidden,
// labels that do not overlap, and targets greyed then dropped when the server goes away.
import { execFileSync } from "node:child_process";
import path from "node:path";
import { describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, openPage, repo, rest, stopCampos, until, useCampos } from "./support.mjs";

// Ray casting: is (x, y) inside the polygon?
function inside([x, y], polygon) {
  let odd = false;
  for (let i = 0, j = polygon.length - 1; i < polygon.length; j = i++) {
    const [xi, yi] = polygon[i], [xj, yj] = polygon[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) odd = !odd;
  }
  return odd;
}

// The rectangles of the visible target labels and area names, in page pixels.
async function labelBoxes(page) {
  return page.evaluate(() => [...document.querySelectorAll("#live-map .target-label, #live-map .area-label")].map((e) => {
    const r = e.getBoundingClientRect();
    return { id: e.textContent, x0: r.left, y0: r.top, x1: r.right, y1: r.bottom };
  }).filter((b) => b.x1 > b.x0));
}

function overlapping(boxes) {
  const pairs = [];
  for (let i = 0; i < boxes.length; i++) {
    for (let j = i + 1; j < boxes.length; j++) {
      const a = boxes[i], b = boxes[j];
      if (a.x0 < b.x1 - 0.5 && b.x0 < a.x1 - 0.5 && a.y0 < b.y1 - 0.5 && b.y0 < a.y1 - 0.5) pairs.push([a.id, b.id]);
    }
  }
  return pairs;
}

describe("the live map of the demo", () => {
  let site;
  const fx = useCampos("campos-map-", () => {
    const video = execFileSync(path.join(repo, "scripts/fetch-vtest"), { encoding: "utf8" }).trim();
    return ["--demo", "true", "--demo-video", video, "--workers", "2"];
  }, async ({ server }) => {
    site = (await rest(server, "GET", "/api/v1/site")).json;
  });

  test("the demo's site has the yard and the PETS camera's ground, and a plan", () => {
    assert.deepEqual(site.areas.map((a) => a.name), ["yard (simulated)", "PETS 2009 View_001's ground"]);
    assert.equal(site.plan.image, "/api/v1/site/plan.png");
    assert.equal(site.coverage.min_person_px, 30);
  });

  // The figure is 3 within 30 s of opening the map; timings never gate a test (a loaded
  // machine starves the video's decoding), so the test waits up to 2 minutes and prints the time
  // it took (8-10 s on an idle machine of this kind).
  test("the PETS camera's people reach the map: at least 3 in its area", async () => {
    const pets = site.areas[1].outline;
    const seen = await openPage(fx.browser, `${fx.server.url}/#/live`);
    const { page, context } = seen;
    await until("the stream to open", () => page.evaluate(() => window.campos.stream.status === "open"), 30000);
    const opened = Date.now();
    const found = await until("3 targets in the PETS area", async () => {
      const now = await page.evaluate(() => ({
        targets: window.campos.stream.targets.map((t) => ({ id: t.id, x: t.x, y: t.y })),
        dots: document.querySelectorAll("#live-map .target-dot").length,
      }));
      const there = now.targets.filter((t) => inside([t.x, t.y], pets));
      // Drawn, not only received: a dot for every target of the same message.
      return there.length >= 3 && now.dots === now.targets.length ? there : null;
    }, 120000, 250);
    console.log(`${found.length} targets in the PETS area ${((Date.now() - opened) / 1000).toFixed(1)} s after the stream opened`);
    await page.screenshot({ path: path.join(artifacts, "map-pets.png") });
    assertClean(seen);
    await context.close();
  });

  test("the site is outlined over its plan, and the first view fits the site", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/live`);
    const { page, context } = seen;
    await page.waitForSelector("#live-map .site-area", { state: "attached" });
    assert.equal(await page.locator("#live-map path.site-area").count(), 2);
    // The plan is drawn, and loaded.
    const plan = await until("the plan image", () => page.evaluate(() => {
      const img = document.querySelector("#live-map img.leaflet-image-layer");
      return img && img.complete && img.naturalWidth > 0 ? { src: img.getAttribute("src"), width: img.naturalWidth } : null;
    }), 15000);
    // Fetched through the API client (a token would go in its header), shown from memory.
    assert.ok(plan.src.startsWith("blob:"), plan.src);
    assert.ok(await page.evaluate(() => performance.getEntriesByType("resource").some((e) => e.name.endsWith("/api/v1/site/plan.png"))));
    assert.equal(plan.width, 800);
    // Every area vertex is in view, and the view is not much wider than the site.
    const xs = site.areas.flatMap((a) => a.outline.map((p) => p[0]));
    const ys = site.areas.flatMap((a) => a.outline.map((p) => p[1]));
    const view = await page.evaluate(() => {
      const m = document.getElementById("live-map");
      return { w: m.clientWidth, h: m.clientHeight };
    });
    const extent = await page.evaluate(([minX, maxX, minY, maxY]) => window.campos.liveMap?.visibleWorld(minX, maxX, minY, maxY), [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)]);
    assert.ok(extent, "the live map tells the tests what it shows (window.campos.liveMap)");
    assert.ok(extent.containsSite, `the site is in view: ${JSON.stringify(extent)}`);
    const siteW = Math.max(...xs) - Math.min(...xs), siteH = Math.max(...ys) - Math.min(...ys);
    assert.ok(extent.width <= 2 * siteW || extent.height <= 2 * siteH, `the view (${extent.width.toFixed(0)} x ${extent.height.toFixed(0)} m on ${view.w} x ${view.h} px) fits the site (${siteW.toFixed(0)} x ${siteH.toFixed(0)} m)`);
    await page.screenshot({ path: path.join(artifacts, "map-site.png") });
    assertClean(seen);
    await context.close();
  });

  test("footprints show each camera's useful ground and can be hidden, and stay hidden", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/live`);
    const { page, context } = seen;
    await until("five footprints", async () => (await page.locator("#live-map path.camera-footprint").count()) === 5, 30000);
    // The simulated cameras' footprints end at their 25 m range: none reaches the PETS area's far side.
    const far = await page.evaluate(() => window.campos.liveMap.footprintExtents());
    for (const f of far.filter((f) => f.name.startsWith("demo-"))) {
      assert.ok(f.maxDistance <= 25.01, `${f.name} reaches ${f.maxDistance.toFixed(1)} m`);
    }
    const pets = far.find((f) => f.name === "pets-view001");
    assert.ok(pets && pets.maxDistance > 25, "the PETS camera sees farther");
    await page.click("#toggle-footprints");
    assert.equal(await page.locator("#live-map path.camera-footprint").count(), 0);
    await page.reload();
    await page.waitForSelector("#live-cameras li");
    await page.waitForTimeout(500);
    assert.equal(await page.locator("#live-map path.camera-footprint").count(), 0, "still hidden after a reload");
    assert.equal(await page.isChecked("#toggle-footprints"), false);
    await page.click("#toggle-footprints");
    await until("five footprints again", async () => (await page.locator("#live-map path.camera-footprint").count()) === 5, 10000);
    assertClean(seen);
    await context.close();
  });

  test("target labels do not overlap, zoomed in or out", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/live`);
    const { page, context } = seen;
    await until("targets", () => page.evaluate(() => window.campos.stream.targets.length >= 5), 60000);
    for (const zoom of [0, -1, -2]) {
      if (zoom < 0) {
        await page.click(".leaflet-control-zoom-out");
        await page.waitForTimeout(600);
      }
      // Several rounds of positions: each redraws the labels. The demo's people come and go, so a
      // round may have few targets; the step counts only if some round showed at least two target
      // labels beside the areas' names, and every target is either labelled or has its hover tip.
      let most = 0;
      for (let round = 0; round < 5 || (most < 2 && round < 40); round++) {
        await page.waitForTimeout(400);
        const boxes = await labelBoxes(page);
        const areaNames = await page.locator("#live-map .area-label").count();
        assert.equal(areaNames, 2, "both areas' names shown");
        most = Math.max(most, boxes.length - areaNames);
        assert.deepEqual(overlapping(boxes), [], `overlapping labels at zoom step ${zoom}`);
      }
      assert.ok(most >= 2, `at most ${most} target labels shown at zoom step ${zoom}`);
    }
    await page.screenshot({ path: path.join(artifacts, "map-labels-zoomed-out.png") });
    assertClean(seen);
    await context.close();
  });

  // Last: it stops the server.
  test("when the server goes away, targets grey, camera states are unknown, then targets go", async () => {
    const seen = await openPage(fx.browser, `${fx.server.url}/#/live`);
    const { page, context } = seen;
    await until("targets", async () => (await page.locator(".target-dot").count()) > 0, 60000);
    // The camera list comes from REST, apart from the stream: on a loaded machine the targets can
    // be drawn before it is, and a server stopped before it arrives leaves no states to check.
    await until("the camera list", async () => (await page.locator("#live-cameras li").count()) === 5, 60000);
    assertClean(seen);
    await stopCampos(fx.server);
    await until("greyed targets", async () => (await page.locator(".target-dot.stale").count()) > 0, 10000);
    const states = await page.locator("#live-cameras li").evaluateAll((lis) => lis.map((li) => li.dataset.state));
    assert.ok(states.length === 5 && states.every((s) => s === "unknown"), JSON.stringify(states));
    assert.equal(await page.locator("#live-stale").isVisible(), true);
    await page.screenshot({ path: path.join(artifacts, "map-down.png") });
    await until("the targets dropped", async () => (await page.locator(".target-dot").count()) === 0, 30000);
    assert.equal(await page.locator("#target-count").textContent(), "0");
    // What went wrong is only what stopping the server causes: the stream's reconnections.
    const other = seen.problems.filter((p) => !/ERR_CONNECTION_REFUSED|WebSocket connection|ERR_CONNECTION_RESET|ERR_EMPTY_RESPONSE/.test(p.text));
    assert.deepEqual(other, []);
    await context.close();
  });
});
