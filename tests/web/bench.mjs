// The control app's performance figures, each with a baseline from the same run:
//
//   node tests/web/bench.mjs --ocelli build/bin/ocelli --out build/web-bench [--phase-s 6]
//
//   1. tracker throughput: `ocelli demo --rate 10000` (as fast as the cluster goes);
//      frame sets/s with no client, then with 3 browsers (Chromium pages drawing the 3-D
//      view), then with 3 WebSocket-only clients (the server's cost without the
//      browsers' own CPU), then with none again;
//   2. latency of the live link at the scenario's rate: the main's 3-D output -> the
//      message handled in the page (p50, p99), 3 pages connected;
//   3. the 3-D view's frame rate in headless Chromium with 200 markers and trails
//      (?synthetic=200: frames made in the page at 60 Hz, through the same code path).
// --pin: the browsers stand for PCs of their own: the demo (main and nodes) runs on
// core 0 and Chromium on core 1 (taskset), so a ratio measures what the server costs the
// tracker, not the browsers' software rendering stealing its core. (On this 2-core
// machine three software-rendering pages on one core may not finish loading.) Without
// it all cores are shared.
// Prints one JSON object and writes it to --out/bench.json.
import crypto from "node:crypto";
import fs from "node:fs";
import http from "node:http";
import os from "node:os";
import path from "node:path";
import { api, launchBrowser, parseArgs, percentile, startDemo, waitFor } from "./harness.mjs";

const args = parseArgs(process.argv.slice(2));
const exe = args.ocelli;
const out = path.resolve(args.out || "web-bench");
const phaseS = Number(args["phase-s"] || 6);
fs.mkdirSync(out, { recursive: true });
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const pin = !!args.pin && os.cpus().length >= 2;
const results = { phase_s: phaseS, pinned: pin ? "demo on core 0, Chromium on core 1" : "no" };
const wrap = pin ? ["taskset", "-c", "0"] : [];
let chromiumPath = process.env.OCELLI_CHROMIUM || "/usr/bin/chromium";
if (pin) {
  const launcher = path.join(out, "chromium-core1.sh");
  fs.writeFileSync(launcher, `#!/bin/sh\nexec taskset -c 1 ${chromiumPath} "$@"\n`, { mode: 0o755 });
  chromiumPath = launcher;
}

// Frame sets processed per second over a phase, from the run's own counter.
async function throughput(url) {
  const a = (await api(url, "api/status")).body.run;
  const t0 = Date.now();
  await sleep(phaseS * 1000);
  const b = (await api(url, "api/status")).body.run;
  return (b.frame_sets_processed - a.frame_sets_processed) / ((Date.now() - t0) / 1000);
}

// A WebSocket client that only reads (what a browser costs the server, without its CPU).
function wsConnect(base) {
  return new Promise((resolve, reject) => {
    const u = new URL("api/live", base);
    const req = http.request({
      host: u.hostname,
      port: u.port,
      path: u.pathname + u.search,
      headers: {
        Connection: "Upgrade",
        Upgrade: "websocket",
        "Sec-WebSocket-Version": "13",
        "Sec-WebSocket-Key": crypto.randomBytes(16).toString("base64"),
      },
    });
    req.on("upgrade", (res, socket) => {
      let bytes = 0;
      socket.on("data", (d) => (bytes += d.length));
      resolve({ close: () => socket.destroy(), bytes: () => bytes });
    });
    req.on("error", reject);
    req.end();
  });
}

const browser = await launchBrowser(chromiumPath);
try {
  // ---- 1. throughput with and without clients ----
  {
    // The papers' circle, long enough that the cluster at full speed does not run out
    // of frames during the phases.
    const scenario = path.join(out, "long-circle.yaml");
    fs.writeFileSync(scenario, "base: builtin:paper-circle-xy-3\nduration_s: 900\n");
    const demo = await startDemo({ exe, outDir: path.join(out, "run-max"), scenario, extra: ["--rate", "10000"], wrap });
    await waitFor("triggering", async () => (await api(demo.url, "api/status")).body.run.frame_sets_processed > 50, 60000);
    const none1 = await throughput(demo.url);
    const pages = [];
    for (let i = 0; i < 3; i++) {
      const p = await (await browser.newContext({ viewport: { width: 1280, height: 720 } })).newPage();
      await p.goto(demo.url, { timeout: 120000 });
      pages.push(p);
    }
    await waitFor("3 browsers", async () => (await api(demo.url, "api/status")).body.server.clients === 3, 30000);
    const browsers = await throughput(demo.url);
    const viewFps = await Promise.all(pages.map((p) => p.evaluate(() => window.__ocelli.fps)));
    for (const p of pages) await p.context().close();
    const sockets = [];
    for (let i = 0; i < 3; i++) sockets.push(await wsConnect(demo.url));
    await waitFor("3 sockets", async () => (await api(demo.url, "api/status")).body.server.clients === 3, 30000);
    const wsOnly = await throughput(demo.url);
    const wsBytes = sockets.map((s) => s.bytes());
    for (const s of sockets) s.close();
    const none2 = await throughput(demo.url);
    const status = (await api(demo.url, "api/status")).body;
    results.throughput = {
      frame_sets_per_s_no_client: none1,
      frame_sets_per_s_3_browsers: browsers,
      frame_sets_per_s_3_websockets: wsOnly,
      frame_sets_per_s_no_client_after: none2,
      ratio_3_browsers: browsers / ((none1 + none2) / 2),
      ratio_3_websockets: wsOnly / ((none1 + none2) / 2),
      browsers_view_fps: viewFps,
      websocket_bytes_received: wsBytes,
      server: status.server,
      note: pin ? "the demo on core 0, the browsers on core 1" : "browsers and tracker share this machine's cores",
    };
    await demo.stop();
  }

  // ---- 2. latency at the scenario's rate ----
  {
    const demo = await startDemo({ exe, outDir: path.join(out, "run-live"), wrap });
    const pages = [];
    for (let i = 0; i < 3; i++) {
      const p = await (await browser.newContext({ viewport: { width: 1280, height: 720 } })).newPage();
      await p.goto(demo.url, { timeout: 120000 });
      pages.push(p);
    }
    await waitFor("frames", () => pages[0].evaluate(() => window.__ocelli.framesReceived > 30), 60000);
    await pages[0].evaluate(() => {
      window.__ocelli.latenciesMs.length = 0;
      window.__ocelli.handledLatenciesMs.length = 0;
    });
    await sleep(Math.max(10, 2 * phaseS) * 1000);
    const lat = await pages[0].evaluate(() => window.__ocelli.latenciesMs);
    const handled = await pages[0].evaluate(() => window.__ocelli.handledLatenciesMs);
    results.latency = {
      frames: lat.length,
      p50_ms: percentile(lat, 50),
      p99_ms: percentile(lat, 99),
      max_ms: Math.max(...lat),
      // The same frames when the page's drawing thread took them (after its current
      // display frame): what the 3-D view lags behind the main.
      handed_to_view_p50_ms: percentile(handled, 50),
      handed_to_view_p99_ms: percentile(handled, 99),
    };
    for (const p of pages) await p.context().close();
    // ---- 3. the 3-D view with 200 markers and trails ----
    const p = await (await browser.newContext({ viewport: { width: 1280, height: 720 } })).newPage();
    await p.goto(`${demo.url}${demo.url.includes("?") ? "&" : "?"}synthetic=200`);
    await waitFor("200 markers", () => p.evaluate(() => window.__ocelli.drawn.length === 200), 30000);
    await sleep(3000); // trails full
    const samples = [];
    for (let i = 0; i < 2 * phaseS; i++) {
      await sleep(500);
      samples.push(await p.evaluate(() => window.__ocelli.fps));
    }
    await p.screenshot({ path: path.join(out, "view3d-200-markers.png") });
    results.view3d_200_markers = { fps_samples: samples, fps_median: percentile(samples, 50), fps_min: Math.min(...samples) };
    await p.context().close();
    await demo.stop();
  }
} finally {
  await browser.close();
}
fs.writeFileSync(path.join(out, "bench.json"), JSON.stringify(results, null, 2));
console.log(JSON.stringify(results, null, 2));
