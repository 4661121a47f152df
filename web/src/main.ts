// The dashboard's entry: the routes, the connection indicator, the role the server gives this
// dashboard's token (session.ts), the token prompt, and the live stream that every view shares.
import "./style.css";
import { api } from "./api";
import { refreshSession, session } from "./session";
import { refreshServerSite } from "./site";
import { stream } from "./stream";
import { clear, h, prompt } from "./ui";
import { calibrateView } from "./views/calibrate";
import { camerasView } from "./views/cameras";
import { historyView } from "./views/history";
import { liveView } from "./views/live";
import { siteView } from "./views/site";
import type { Unmount, View } from "./views/view";

// The 3-D view brings three.js, most of the dashboard's code: it loads when first opened.
const lazy3d: View = (root, params) => {
  let inner: Unmount | null = null;
  let gone = false;
  import("./views/view3d").then(
    (m) => { if (!gone) inner = m.view3d(root, params); },
    (e) => root.appendChild(h("p", { class: "page err" }, `The 3-D view did not load: ${String(e)}`)));
  return () => {
    gone = true;
    inner?.();
  };
};

const routes: Record<string, View> = {
  live: liveView,
  cameras: camerasView,
  calibrate: calibrateView,
  history: historyView,
  "3d": lazy3d,
  site: siteView,
};

const main = document.getElementById("view")!;
let unmount: Unmount | null = null;

function route(): void {
  const parts = location.hash.replace(/^#\/?/, "").split("/").filter((p) => p.length > 0).map(decodeURIComponent);
  const name = parts[0] && routes[parts[0]] ? parts[0] : "live";
  if (unmount) unmount();
  unmount = null;
  clear(main);
  main.dataset.view = name;
  for (const a of Array.from(document.querySelectorAll<HTMLAnchorElement>("#nav a"))) {
    a.classList.toggle("active", a.dataset.route === name || (name === "calibrate" && a.dataset.route === "cameras"));
  }
  unmount = routes[name](main, parts.slice(1));
}

// The connection indicator: the stream's state, and whether REST reached the server.
const indicator = document.getElementById("connection")!;
function showConnection(): void {
  let text: string, cls: string;
  if (!api.reachable) {
    text = "campos is unreachable: retrying";
    cls = "down";
  } else if (stream.status === "open") {
    text = "live";
    cls = "up";
  } else if (stream.status === "connecting") {
    text = "connecting…";
    cls = "wait";
  } else {
    text = `stream ${stream.statusDetail || "closed"}: reconnecting`;
    cls = "down";
  }
  indicator.textContent = text;
  indicator.className = `connection ${cls}`;
}
stream.onStatus(showConnection);
api.onReachability(showConnection);

// The role, beside the connection: what this dashboard's token may do ("open" when the server
// needs no token, and anyone who reaches it may change everything).
const roleBadge = document.getElementById("role")!;
function showRole(): void {
  const s = session();
  roleBadge.hidden = s === null;
  document.body.dataset.role = s?.role ?? "unknown";
  if (!s) return;
  roleBadge.dataset.role = s.role;
  roleBadge.className = `role ${s.role}`;
  if (s.role === "viewer") {
    roleBadge.textContent = "viewer";
    roleBadge.title = "This dashboard's token is a viewer's: it shows the site and changes nothing";
  } else if (s.token_required) {
    roleBadge.textContent = "operator";
    roleBadge.title = "This dashboard's token is an operator's: it may change cameras, calibrations and the site";
  } else {
    roleBadge.textContent = "open";
    roleBadge.title = "This campos server needs no token: anyone who reaches it may change everything";
  }
}

// The session and the site, read again (a new token, a role that changed), then the view again.
// One reload at a time: a call while one runs makes it read once more before the view is shown.
let reloading: Promise<void> | null = null;
let readAgain = false;
function reload(): Promise<void> {
  if (reloading) {
    readAgain = true;
    return reloading;
  }
  reloading = (async () => {
    try {
      do {
        readAgain = false;
        await Promise.all([refreshSession(), refreshServerSite()]);
      } while (readAgain);
    } finally {
      reloading = null;
      showRole();
      route();
    }
  })();
  return reloading;
}

// A server that was unreachable when the page loaded gave no session: read it once it answers.
api.onReachability((reachable) => {
  if (reachable && session() === null) void reload();
});

// A 403 may mean that the token's role changed on the server (its token files were reloaded):
// read the session again, and show the view anew when it did.
api.onForbidden(async () => {
  if (await refreshSession()) {
    showRole();
    route();
  }
});

// A 401 from REST means the server has a token and ours is missing or wrong: ask for it once.
let asking = false;
api.onUnauthorized(async () => {
  if (asking) return;
  asking = true;
  const values = await prompt("This campos server needs its API token",
    [{ name: "token", label: "API token", type: "password", value: "" }], "Use this token");
  asking = false;
  if (values && values.token) {
    api.token = values.token.trim();
    stream.restart();
    await reload();
  }
});

// The page may also be opened with ?token=... (kept, then removed from the address bar).
const params = new URLSearchParams(location.search);
const fromUrl = params.get("token");
if (fromUrl) {
  api.token = fromUrl;
  params.delete("token");
  const rest = params.toString();
  history.replaceState(null, "", location.pathname + (rest ? `?${rest}` : "") + location.hash);
}

// What the page knows, for the browser tests and for curious operators at the console.
(window as unknown as { campos: unknown }).campos = { stream, api };

window.addEventListener("hashchange", route);
stream.start();
showConnection();
// The session and the site's areas and plan first: the first view knows its role, and the first
// map fits the site.
void reload();
document.body.appendChild(h("footer", { class: "sr-only" }, "campos dashboard"));
