// What this dashboard may do, as the server says (GET /api/v1/session): its role — an operator
// changes cameras, calibrations and the site, a viewer only looks — whether the server asks for a
// token at all, and the street map's tile URL template (campos serve --map-tiles), the one tile
// host the page's Content-Security-Policy lets images come from. The views hide what the role
// cannot do; the server refuses it anyway (403), so this is for the user's eyes, not a lock.
import { api, ApiError } from "./api";

export type Role = "operator" | "viewer" | "open";

export interface Session {
  role: Role;
  token_required: boolean;
  map_tiles: string;
}

// The server's default template (api/api.hpp kDefaultMapTiles), for a session
// that does not name one.
export const DEFAULT_TILES = "https://tile.openstreetmap.org/{z}/{x}/{y}.png";

let current: Session | null = null;

function parse(body: unknown): Session | null {
  if (typeof body !== "object" || body === null) return null;
  const b = body as Record<string, unknown>;
  const role = b.role === "operator" || b.role === "viewer" || b.role === "open" ? b.role : null;
  if (!role) return null;
  return {
    role,
    token_required: b.token_required === true,
    map_tiles: typeof b.map_tiles === "string" && b.map_tiles ? b.map_tiles : DEFAULT_TILES,
  };
}

// Reads the session again; resolves to true when it changed (the role, or the tiles). Without an
// answer (no token yet: the 401 opens the token prompt; the server unreachable) the session is
// unknown, which shows no write control.
export async function refreshSession(): Promise<boolean> {
  let next: Session | null = null;
  try {
    next = parse(await api.get<unknown>("/api/v1/session"));
  } catch (e) {
    if (!(e instanceof ApiError)) throw e;
  }
  const changed = JSON.stringify(next) !== JSON.stringify(current);
  current = next;
  return changed;
}

export function session(): Session | null {
  return current;
}

// True when the role may change things: an operator, or anyone on a server without tokens.
export function canWrite(): boolean {
  return current !== null && current.role !== "viewer";
}

export function mapTiles(): string {
  return current?.map_tiles ?? DEFAULT_TILES;
}
