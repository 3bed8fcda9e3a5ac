import { defineConfig } from "vite";

// The main serves the built files itself (relative URLs, any mount point); the build
// folder is given by the CMake target (OCELLI_WEB_OUT), dist/ otherwise.
export default defineConfig({
  base: "./",
  build: {
    outDir: process.env.OCELLI_WEB_OUT || "dist",
    emptyOutDir: true,
    chunkSizeWarningLimit: 1200,
    sourcemap: false,
  },
});
