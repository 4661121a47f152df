// What the dashboard's end-to-end tests (tests/web/*.test.mjs) share: a real campos server on a
// loopback port, REST calls, polling, the pinhole maths of a calibration, and pages in headless
// Chromium (Debian's /usr/bin/chromium, driven by playwright-core; no browser download) that
// record every console error, uncaught exception and failed request.
//
// Run by ctest, one test per file (tests/CMakeLists.txt sets CAMPOS_BIN, CAMPOS_WEB_ARTIFACTS and
// CAMPOS_NODE_MODULES); by hand:
//   CAMPOS_BIN=build/release/campos node --test tests/web/dashboard.test.mjs
import { spawn } from "node:child_process";
import { mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { createRequire } from "node:module";
import { tmpdir } from "node:os";
import path from "node:path";
import { after, before } from "node:test";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
export const repo = path.resolve(here, "../..");
const nodeModules = process.env.CAMPOS_NODE_MODULES ?? path.join(repo, "web/node_modules");
export const { chromium } = createRequire(path.join(nodeModules, "playwright-core/package.json"))("playwright-core");
export const bin = path.resolve(process.env.CAMPOS_BIN ?? path.join(repo, "build/release/campos"));
export const artifacts = process.env.CAMPOS_WEB_ARTIFACTS ?? path.join(repo, "build/web-artifacts");
export const chromiumPath = process.env.CAMPOS_CHROMIUM ?? "/usr/bin/chromium";
mkdirSync(artifacts, { recursive: true });

// A campos server on a free loopback port; resolves once it logs "listening".
export function startCampos(args, dir) {
  return new Promise((resolve, reject) => {
    const child = spawn(bin, ["serve", "--listen", "127.0.0.1:0", "--db", path.join(dir, "campos.db"), "--log-level", "info", ...args],
      { stdio: ["ignore", "pipe", "pipe"], cwd: dir });
    let log = "";
    const onData = (chunk) => {
      log += chunk.toString();
      for (const line of log.split("\n")) {
        if (!line.includes('"listening"')) continue;
        try {
          const port = JSON.parse(line).port;
          if (port) {
            child.stdout.off("data", onData);
            child.stderr.off("data", onData);
            resolve({ child, port, url: `http://127.0.0.1:${port}`, log: () => log });
            return;
          }
        } catch { /* a partial line */ }
      }
    };
    child.stdout.on("data", onData);
    child.stderr.on("data", onData);
    child.on("error", (e) => reject(new Error(`cannot start ${bin}: ${e.message}`)));
    child.on("exit", (code) => reject(new Error(`campos exited (${code}) before listening:\n${log}`)));
    setTimeout(() => reject(new Error(`campos did not listen within 60 s:\n${log}`)), 60000).unref();
  });
}

export function stopCampos(server) {
  return new Promise((resolve) => {
    if (!server || server.child.exitCode !== null) return resolve();
    server.child.once("exit", () => resolve());
    server.child.kill("SIGTERM");
  });
}

// What the tests of one describe block share: a campos server started in a fresh temporary
// folder and a headless browser. Registers the block's before and after hooks and returns the
// fixture, whose dir, server and browser are set once `before` has run. `args` are the server's
// arguments (or a function giving them, called in `before`); `started(fixture)`, when given, runs
// once the server listens and before the browser starts (to follow its log, or wait for data).
// `after` closes the browser, stops the server (if a test has not) and removes the folder.
export function useCampos(prefix, args, started) {
  const fixture = { dir: null, server: null, browser: null };
  before(async () => {
    const serverArgs = typeof args === "function" ? args() : args;
    fixture.dir = mkdtempSync(path.join(tmpdir(), prefix));
    fixture.server = await startCampos(serverArgs, fixture.dir);
    if (started) await started(fixture);
    fixture.browser = await launchBrowser();
  });
  after(async () => {
    await fixture.browser?.close();
    await stopCampos(fixture.server);
    if (fixture.dir) rmSync(fixture.dir, { recursive: true, force: true });
  });
  return fixture;
}

export async function rest(server, method, p, body, token) {
  const headers = { Accept: "application/json" };
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (token) headers.Authorization = `Bearer ${token}`;
  const res = await fetch(server.url + p, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const text = await res.text();
  return { status: res.status, json: text && res.headers.get("content-type")?.includes("json") ? JSON.parse(text) : null };
}

// Polls f until it returns something truthy, or fails after timeoutMs with what it last saw.
export async function until(what, f, timeoutMs = 120000, periodMs = 250) {
  const end = Date.now() + timeoutMs;
  let last;
  while (Date.now() < end) {
    last = await f();
    if (last) return last;
    await new Promise((r) => setTimeout(r, periodMs));
  }
  throw new Error(`timed out waiting for ${what} (last: ${JSON.stringify(last)})`);
}

// X_c = R X_w + t, then the pinhole (the demo's simulated cameras have no distortion).
export function project(cal, [x, y, z]) {
  const R = cal.camera_from_world.rotation, t = cal.camera_from_world.translation_m;
  const c = [0, 1, 2].map((i) => R[i][0] * x + R[i][1] * y + R[i][2] * z + t[i]);
  const { fx, fy, cx, cy } = cal.intrinsics;
  const skew = cal.intrinsics.skew ?? 0;
  return [fx * (c[0] / c[2]) + skew * (c[1] / c[2]) + cx, fy * (c[1] / c[2]) + cy];
}

// The ground point (z = 0) seen at pixel (u, v).
export function groundAt(cal, u, v) {
  const R = cal.camera_from_world.rotation, t = cal.camera_from_world.translation_m;
  const { fx, fy, cx, cy } = cal.intrinsics;
  const d = [(u - cx) / fx, (v - cy) / fy, 1];
  const world = [0, 1, 2].map((j) => R[0][j] * d[0] + R[1][j] * d[1] + R[2][j] * d[2]);
  const centre = [0, 1, 2].map((j) => -(R[0][j] * t[0] + R[1][j] * t[1] + R[2][j] * t[2]));
  const s = -centre[2] / world[2];
  return [centre[0] + s * world[0], centre[1] + s * world[1], 0];
}

export const launchArgs = ["--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
  "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"];

export function launchBrowser() {
  return chromium.launch({ executablePath: chromiumPath, args: launchArgs });
}

// A headless Chromium whose environment is `env` instead of this process's: HOME pointing at a
// home whose NSS database (~/.pki/nssdb) trusts a test CA, which is where Chromium on Linux
// looks for the roots a user added (tests/web/tls.test.mjs).
export function launchBrowserWithEnv(env) {
  return chromium.launch({ executablePath: chromiumPath, args: launchArgs, env });
}

// A new page (in its own context) that records, in `problems`, every console error, uncaught
// exception, failed request, HTTP answer of 400 or more, and Content-Security-Policy violation (the
// document's securitypolicyviolation events, from before the page's first script, handed to the
// test through a binding). A test ends with assertClean(problems): normal use of the dashboard
// makes none. A test that provokes a refusal on purpose names the requests it expects to be
// refused (expectRefused), each of which must then have happened; nothing else is let through.
// With `token`, the dashboard knows the API token from the start (as after a user typed it once).
// `policy` is the Content-Security-Policy the page was served with.
export async function openPage(browser, url, { width = 1400, height = 900, token } = {}) {
  const context = await browser.newContext({ viewport: { width, height } });
  const problems = [];
  const refused = [];  // the answers >= 400: {method, url, status}
  await context.exposeBinding("__camposCspViolation", (_source, v) => problems.push({ kind: "csp", ...v,
    text: `${v.disposition} ${v.directive} refused ${v.blocked || "(inline)"} at ${v.source}:${v.line}${v.sample ? ` (${v.sample})` : ""}` }));
  await context.addInitScript(() => {
    document.addEventListener("securitypolicyviolation", (e) => {
      window.__camposCspViolation({ directive: e.effectiveDirective, blocked: e.blockedURI, source: e.sourceFile,
        line: e.lineNumber, sample: e.sample, disposition: e.disposition });
    });
  });
  if (token) await context.addInitScript((t) => localStorage.setItem("campos.token", t), token);
  const page = await context.newPage();
  page.on("console", (m) => { if (m.type() === "error") problems.push({ kind: "console", text: m.text() }); });
  page.on("pageerror", (e) => problems.push({ kind: "exception", text: String(e) }));
  page.on("requestfailed", (r) => {
    // A request the page itself abandoned (a view closed, an image replaced) is not a failure.
    const why = r.failure()?.errorText ?? "";
    if (why === "net::ERR_ABORTED") return;
    problems.push({ kind: "requestfailed", text: `${r.method()} ${r.url()}: ${why}` });
  });
  page.on("response", (r) => {
    if (r.status() >= 400) refused.push({ method: r.request().method(), url: r.url(), status: r.status() });
  });
  const response = await page.goto(url);
  const policy = response?.headers()["content-security-policy"] ?? "";
  return { page, context, problems, refused, policy };
}

// Fails unless the page made no problems and was served with a Content-Security-Policy that
// allows no inline script (so that every test of the dashboard runs under it). `expected` lists
// the refusals the test provoked, as {method, path (a substring of the URL), status}; each must
// have happened, and every console error must be Chromium's line for one of them.
export function assertClean({ problems, refused, policy }, expected = []) {
  const unexpected = refused.filter((r) => !expected.some((e) => e.method === r.method && r.url.includes(e.path) && e.status === r.status));
  const missing = expected.filter((e) => !refused.some((r) => e.method === r.method && r.url.includes(e.path) && e.status === r.status));
  const statuses = new Set(refused.filter((r) => !unexpected.includes(r)).map((r) => r.status));
  const errors = problems.filter((p) => {
    if (p.kind !== "console") return true;
    const m = /^Failed to load resource: the server responded with a status of (\d+)/.exec(p.text);
    return !(m && statuses.has(Number(m[1])));
  });
  const unguarded = /(^|;)\s*script-src 'self'\s*(;|$)/.test(policy ?? "") ? null : policy ?? "(none)";
  if (unexpected.length || missing.length || errors.length || unguarded !== null) {
    throw new Error("the page was not clean:\n" + JSON.stringify({ unexpected, missing, errors, unguarded }, null, 2));
  }
}
