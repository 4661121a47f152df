// The dashboard over HTTPS, in headless Chromium that trusts the test's CA for real: a CA and a
// server certificate for localhost and 127.0.0.1 made with the `openssl` command, the CA added to
// an NSS database (`certutil`, Debian's libnss3-tools) in a temporary HOME, and Chromium started
// with that HOME; no certificate error is ignored. The page loads over https:// with no console
// errors and HSTS, and its live stream connects over wss:// and receives messages. A Chromium
// without that database refuses the same server, which shows that the trust is the database's.
import { execFileSync } from "node:child_process";
import { mkdirSync, mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import path from "node:path";
import { after, before, describe, test } from "node:test";
import assert from "node:assert/strict";
import { artifacts, assertClean, launchBrowserWithEnv, openPage, startCampos, stopCampos, until } from "./support.mjs";

const SERIAL = 4660;  // 0x1234

// ca.pem (and its key) and server.pem / server.key signed by it, in `dir`.
function makeCertificates(dir) {
  const file = (name) => path.join(dir, name);
  writeFileSync(file("ca.cnf"), [
    "[req]", "distinguished_name = dn", "prompt = no", "x509_extensions = ca",
    "[dn]", "O = campos tests", "CN = campos web test CA",
    "[ca]", "basicConstraints = critical,CA:TRUE", "keyUsage = critical,keyCertSign,cRLSign",
    "subjectKeyIdentifier = hash", ""].join("\n"));
  writeFileSync(file("server.cnf"), [
    "[req]", "distinguished_name = dn", "prompt = no",
    "[dn]", "O = campos tests", "CN = localhost",
    "[server]", "basicConstraints = critical,CA:FALSE", "keyUsage = critical,digitalSignature",
    "extendedKeyUsage = serverAuth", "subjectAltName = DNS:localhost,IP:127.0.0.1",
    "subjectKeyIdentifier = hash", "authorityKeyIdentifier = keyid:always", ""].join("\n"));
  const openssl = (...args) => execFileSync("openssl", args, { cwd: dir, stdio: ["ignore", "pipe", "pipe"] });
  const ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes"];
  openssl("req", "-x509", "-config", "ca.cnf", ...ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "30");
  openssl("req", "-new", "-config", "server.cnf", ...ec, "-keyout", "server.key", "-out", "server.csr");
  openssl("x509", "-req", "-in", "server.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-set_serial", String(SERIAL),
    "-days", "30", "-extfile", "server.cnf", "-extensions", "server", "-out", "server.pem");
  return { ca: file("ca.pem"), cert: file("server.pem"), key: file("server.key") };
}

// A HOME whose NSS database trusts `ca` to identify web servers ("C,,").
function homeTrusting(dir, ca) {
  const nssdb = path.join(dir, ".pki", "nssdb");
  mkdirSync(nssdb, { recursive: true });
  execFileSync("certutil", ["-d", `sql:${nssdb}`, "-N", "--empty-password"], { stdio: "pipe" });
  execFileSync("certutil", ["-d", `sql:${nssdb}`, "-A", "-t", "C,,", "-n", "campos-test", "-i", ca], { stdio: "pipe" });
  const listed = execFileSync("certutil", ["-d", `sql:${nssdb}`, "-L"], { encoding: "utf8" });
  assert.match(listed, /campos-test\s+C,,/);
  return dir;
}

describe("dashboard over HTTPS", () => {
  let dir, certs, server, trusting, untrusting;

  before(async () => {
    dir = mkdtempSync(path.join(tmpdir(), "campos-web-tls-"));
    certs = makeCertificates(dir);
    server = await startCampos(["--tls-cert", certs.cert, "--tls-key", certs.key,
      "--demo", "true", "--demo-video", "none", "--workers", "1"], dir);
    const home = homeTrusting(path.join(dir, "home"), certs.ca);
    trusting = await launchBrowserWithEnv({ ...process.env, HOME: home });
    const bare = path.join(dir, "bare-home");
    mkdirSync(bare);
    untrusting = await launchBrowserWithEnv({ ...process.env, HOME: bare });
  });

  after(async () => {
    await trusting?.close();
    await untrusting?.close();
    await stopCampos(server);
    if (dir) rmSync(dir, { recursive: true, force: true });
  });

  test("the page loads over https and the stream connects over wss", async () => {
    const url = `https://localhost:${server.port}/#/live`;
    // openPage records every console error, failed request and answer >= 400 from the start;
    // the reload is seen whole, its WebSocket included.
    const { page, context: pageContext, ...seen } = await openPage(trusting, url);
    const sockets = [];
    page.on("websocket", (ws) => sockets.push(ws.url()));
    const response = await page.reload();
    assert.equal(response.status(), 200);
    assert.equal(response.headers()["strict-transport-security"], "max-age=31536000");
    assert.equal(response.headers()["x-content-type-options"], "nosniff");
    assert.equal(await page.evaluate(() => location.protocol), "https:");
    const security = await response.securityDetails();
    assert.ok(security, "the page came over TLS");
    assert.match(security.protocol, /^TLS 1\.[23]$/);
    assert.equal(security.subjectName, "localhost");
    assert.equal(security.issuer, "campos web test CA");
    await until("the stream to open", () => page.evaluate(() => window.campos.stream.status === "open"), 60000);
    assert.ok(sockets.length > 0 && sockets.every((u) => u.startsWith(`wss://localhost:${server.port}/api/v1/stream`)),
      `the stream's WebSocket is wss:// (${JSON.stringify(sockets)})`);
    // Messages come through it: the cameras' states, then positions.
    await until("the cameras' states", () => page.evaluate(() => window.campos.stream.cameras.size >= 1), 60000);
    await until("positions messages", () => page.evaluate(() => window.campos.stream.messages > 0), 120000);
    await page.screenshot({ path: path.join(artifacts, "tls-live.png") });
    assertClean(seen);
    await pageContext.close();
  });

  test("a browser that does not trust the CA refuses the server", async () => {
    const context = await untrusting.newContext();
    const page = await context.newPage();
    await assert.rejects(page.goto(`https://localhost:${server.port}/`), /ERR_CERT_AUTHORITY_INVALID/);
    await context.close();
  });
});
