// The dashboard's build: one page, its script and stylesheet, every image inlined, into the folder
// the build names with --outDir (CMake's build tree; campos embeds what is there).
import { defineConfig } from "vite";

// `npm run dev` proxies the API to the campos at CAMPOS_URL (default http://127.0.0.1:8080).
const campos = process.env.CAMPOS_URL ?? "http://127.0.0.1:8080";

export default defineConfig({
  base: "/",
  build: {
    outDir: "dist",
    emptyOutDir: true,
    assetsInlineLimit: 100000000,
    chunkSizeWarningLimit: 2000,
    sourcemap: false,
    target: "es2020",
  },
  server: {
    proxy: {
      "/api": { target: campos, ws: true },
      "/readyz": campos,
      "/healthz": campos,
    },
  },
});
