// End-to-end: Debian's Chromium (headless, through playwright-core) against `ocelli demo`.
//
//   node tests/web/e2e.mjs --ocelli build/bin/ocelli --out build/web-e2e
//
// Checks, each against a ground truth:
//   - the page loads with no console errors or page errors;
//   - the 3-D view draws the scenario's 3 markers with IDs, and they move;
//   - a detection parameter changed in the form is applied by every node and read
//     back through the API;
//   - a recording started, stopped and downloaded from the page has a CSV within
//     0.2 mm of the simulator's truth (truth.csv of the run) for every row;
//   - a calibration of the simulated rig run from the page (Zhang + rig adjustment on
//     the whole view plan) gives the rig within the calibration tests' bounds
//     (rig_calibration_test: f within 0.1 %, principal point within 0.5 px, camera
//     centres within 0.1 mm);
//   - screenshots of every panel go to --out.
// Time limits scale with OCELLI_E2E_SLOWNESS (default 1) for slow machines.
import fs from "node:fs";
import path from "node:path";
import { api, launchBrowser, parseArgs, percentile, readCsv, startDemo, waitFor } from "./harness.mjs";

const args = parseArgs(process.argv.slice(2));
const exe = args.ocelli;
const out = path.resolve(args.out || "web-e2e");
const slow = Number(process.env.OCELLI_E2E_SLOWNESS || 1);
const s = (ms) => ms * slow;
fs.mkdirSync(out, { recursive: true });

const failures = [];
function check(ok, what) {
  console.log(`${ok ? "ok  " : "FAIL"} ${what}`);
  if (!ok) failures.push(what);
}

// The demo's scenario (the papers' circle) at its real rate: the live checks happen while
// it runs, truth.csv is written when it ends. One turn of the circle is 126 s, which a
// loaded machine can spend before the calibration is applied; 300 s of it (the circle
// goes on turning) keep the run going, and the test ends it from the page's Stop button.
const DURATION_S = 300;
const scenario = path.join(out, "long-circle.yaml");
fs.writeFileSync(scenario, `base: builtin:paper-circle-xy-3\nduration_s: ${DURATION_S}\n`);
const demo = await startDemo({ exe, outDir: path.join(out, "run"), duration: DURATION_S, scenario });
console.log(`demo at ${demo.url}`);
const browser = await launchBrowser();
const consoleErrors = [];
let exitCode = 1;
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 720 }, acceptDownloads: true });
  const page = await context.newPage();
  page.on("console", (m) => {
    if (m.type() === "error") consoleErrors.push(m.text());
  });
  page.on("pageerror", (e) => consoleErrors.push(String(e)));
  await page.goto(demo.url);
  const shot = (name) => page.screenshot({ path: path.join(out, `${name}.png`) });

  // ---- 3 markers with IDs move in the 3-D view ----
  const first = await waitFor(
    "3 markers drawn",
    () => page.evaluate(() => (window.__ocelli?.drawn?.length === 3 ? window.__ocelli.drawn : null)),
    s(30000),
  );
  const ids = first.map((m) => m.id).sort();
  check(new Set(ids).size === 3, `3 distinct marker IDs drawn (${ids})`);
  await page.waitForTimeout(1500);
  const later = await page.evaluate(() => window.__ocelli.drawn);
  const moved = first.every((m) => {
    const n = later.find((k) => k.id === m.id);
    return n && Math.hypot(n.p[0] - m.p[0], n.p[1] - m.p[1], n.p[2] - m.p[2]) > 1;
  });
  check(moved, "every marker moved more than 1 mm in 1.5 s (the circle runs at 5 mm/s)");
  const legendIds = await page.locator("#view3d-legend .legend-row b").allTextContents();
  check(ids.every((id) => legendIds.includes(`ID ${id}`)), `the view lists the IDs (${legendIds})`);
  await waitFor(
    "camera thumbnails with detections",
    async () => (await page.locator(".cam-info").allTextContents()).every((t) => /frame \d+ · [1-9]\d* det\./.test(t)),
    s(20000),
  );
  await shot("01-overview");
  await page.locator("#view3d").screenshot({ path: path.join(out, "02-view3d.png") });
  await page.locator("#cameras").screenshot({ path: path.join(out, "03-cameras.png") });

  // ---- nodes ----
  const status = (await api(demo.url, "api/status")).body;
  check(status.nodes.length === 2 && status.nodes.every((n) => n.online), "2 nodes online");
  await page.locator("#right").screenshot({ path: path.join(out, "04-nodes.png") });

  // ---- a parameter change, applied and read back ----
  await page.click('button[data-tab="parameters"]');
  const minRadius = page.locator('input[name="camera_stage.min_radius_px"]');
  await waitFor("the parameter form", async () => (await minRadius.inputValue()) !== "", s(10000));
  const before = Number(await minRadius.inputValue());
  const wanted = before === 3 ? 2.5 : 3;
  await minRadius.fill(String(wanted));
  await page.click("#btn-apply-params");
  const readBack = await waitFor(
    "the new value read back",
    async () => {
      const p = (await api(demo.url, "api/parameters")).body;
      return p.values["camera_stage.min_radius_px"] === wanted ? p : null;
    },
    s(10000),
  );
  check(!!readBack, `camera_stage.min_radius_px ${before} -> ${wanted}, read back through the API`);
  const applied = await waitFor(
    "every node to apply it",
    async () => {
      const st = (await api(demo.url, "api/status")).body;
      return st.nodes.every((n) => n.controls_applied >= n.controls_sent && n.controls_sent > 0) ? st : null;
    },
    s(10000),
  );
  check(applied.nodes.every((n) => n.control_refusal === ""), "no node refused the parameter");
  // Every tracker option, edited as the settings file in the page: a 2-D tracking value
  // goes to the nodes, a 3-D tracking value restarts the main's 3-D tracker.
  const yamlBefore = await page.inputValue("#tracker-yaml");
  check(/max_coast_s: 1\n/.test(yamlBefore) && /reward_c_px: 5\n/.test(yamlBefore), "the tracker settings shown in the page");
  const sentBefore = (await api(demo.url, "api/status")).body.nodes.map((n) => n.controls_sent);
  await page.fill("#tracker-yaml", yamlBefore.replace("max_coast_s: 1\n", "max_coast_s: 0.8\n").replace("reward_c_px: 5\n", "reward_c_px: 6\n"));
  await page.click("#btn-apply-tracker");
  const settingsBack = await waitFor(
    "the settings read back",
    async () => {
      const y = (await api(demo.url, "api/parameters")).body.tracker_yaml;
      return /max_coast_s: 0.8\n/.test(y) && /reward_c_px: 6\n/.test(y) ? y : null;
    },
    s(10000),
  );
  check(!!settingsBack, "tracker settings applied and read back through the API (max_coast_s 0.8, reward_c_px 6)");
  await waitFor(
    "every node to apply the settings",
    async () => {
      const st = (await api(demo.url, "api/status")).body;
      return st.nodes.every((n, i) => n.controls_sent > sentBefore[i] && n.controls_applied >= n.controls_sent) ? st : null;
    },
    s(10000),
  );
  check((await api(demo.url, "api/status")).body.nodes.every((n) => n.control_refusal === ""), "no node refused the settings");
  const bad = await api(demo.url, "api/parameters", { method: "PUT", body: JSON.stringify({ values: { tracker_yaml: "tracking_3d:\n  max_coast_s: -3\n" } }) });
  check(bad.status === 400 && /tracker settings:2: tracking_3d.max_coast_s/.test(bad.body.error), `a bad setting refused with its line (${bad.body.error})`);
  await waitFor("markers after the restart", async () => (await page.evaluate(() => window.__ocelli.drawn)).length === 3, s(10000));
  await page.locator("#tracker-yaml").scrollIntoViewIfNeeded();
  await page.locator("#right").screenshot({ path: path.join(out, "05-parameters.png") });

  // ---- pause and resume tracking from the top bar ----
  await page.click("#btn-pause-run");
  const pausedAt = await waitFor("paused", async () => { const r = (await api(demo.url, "api/status")).body.run; return r.paused && r.state === "paused" ? r : null; }, s(10000));
  await page.waitForTimeout(300); // frame sets already triggered finish
  const p0 = (await api(demo.url, "api/status")).body.run.frame_sets_processed;
  await page.waitForTimeout(1000);
  const p1 = (await api(demo.url, "api/status")).body.run.frame_sets_processed;
  check(p1 === p0 && (await page.textContent("#btn-pause-run")) === "Start", `paused: no frame set in 1 s (${p0} -> ${p1}), the button offers Start`);
  await page.click("#btn-pause-run");
  await waitFor("resumed", async () => (await api(demo.url, "api/status")).body.run.frame_sets_processed > p1 + 15, s(10000));
  check(pausedAt.paused, "tracking resumed from the page");

  // ---- a recording: start, stop, download ----
  await page.click('button[data-tab="recording"]');
  await page.fill("#rec-name", "e2e-take");
  await page.click("#btn-rec-start");
  await waitFor(
    "90 frames recorded",
    async () => {
      const r = (await api(demo.url, "api/recordings")).body;
      const e = r.recordings.find((x) => x.name === "e2e-take");
      return e && e.rows >= 270;
    },
    s(20000),
  );
  await page.locator("#right").screenshot({ path: path.join(out, "06-recording-active.png") });
  await page.click("#btn-rec-stop");
  const link = page.locator('tr[data-recording="e2e-take"] a', { hasText: "CSV" });
  await link.waitFor({ timeout: s(10000) });
  const downloads = {};
  for (const f of ["CSV", "TRC", "C3D"]) {
    const [dl] = await Promise.all([
      page.waitForEvent("download"),
      page.locator('tr[data-recording="e2e-take"] a', { hasText: f }).click(),
    ]);
    const p = path.join(out, `e2e-take.${f.toLowerCase()}`);
    await dl.saveAs(p);
    downloads[f] = p;
  }
  check(fs.statSync(downloads.TRC).size > 500 && fs.statSync(downloads.C3D).size > 512, "TRC and C3D downloaded");
  await page.locator("#right").screenshot({ path: path.join(out, "07-recording.png") });

  // ---- camera settings: the simulated source refuses, and the page says so ----
  await page.click('button[data-tab="camera-settings"]');
  const card = page.locator('.settings-card[data-camera="0"]');
  await card.locator('input[name="exposure_us"]').fill("1500");
  await card.locator("button").click();
  await waitFor("the refusal shown", async () => /refused/.test(await card.locator(".refusal").textContent()), s(10000));
  check(true, "camera settings sent; the simulated camera's refusal is shown");
  await page.locator("#right").screenshot({ path: path.join(out, "08-camera-settings.png") });

  // ---- marker plot ----
  await page.click('button[data-tab="marker-plot"]');
  await page.waitForTimeout(1500);
  await page.locator("#right").screenshot({ path: path.join(out, "09-marker-plot.png") });

  // Latency of the live link, measured in the page: main's 3-D output -> message handled.
  const lat = await page.evaluate(() => window.__ocelli.latenciesMs);
  const fps = await page.evaluate(() => window.__ocelli.fps);
  console.log(
    `live link: ${lat.length} frames, latency p50 ${percentile(lat, 50).toFixed(2)} ms, p99 ${percentile(lat, 99).toFixed(2)} ms; view ${fps} fps`,
  );

  // ---- calibration of the simulated rig from the page ----
  await page.click('button[data-tab="calibration"]');
  await page.click('#calib-method button[data-method="zhang"]');
  await page.click("#btn-capture-1"); // the reference view: the plan becomes known
  await waitFor("the first capture", async () => (await api(demo.url, "api/calibration")).body.captures === 1 && !(await api(demo.url, "api/calibration")).body.job, s(30000));
  await page.waitForTimeout(1200);
  await page.click("#btn-capture-20");
  await waitFor("20 more captures", async () => { const c = (await api(demo.url, "api/calibration")).body; return c.captures === 21 && !c.job; }, s(120000), 500);
  await page.waitForTimeout(1200);
  await page.locator("#right").screenshot({ path: path.join(out, "10-calibration-capturing.png") });
  await page.click("#btn-capture-all");
  const captured = await waitFor(
    "the whole view plan captured",
    async () => {
      const c = (await api(demo.url, "api/calibration")).body;
      return !c.job && c.captures === c.planned_captures ? c : null;
    },
    s(600000),
    1000,
  );
  console.log(`calibration: ${captured.captures} captures, ${captured.board_views} board views, ${captured.views_not_found} not found`);
  await page.waitForTimeout(1200);
  await page.click("#btn-calib-run");
  const calibrated = await waitFor(
    "the calibration result",
    async () => {
      const c = (await api(demo.url, "api/calibration")).body;
      if (c.error) throw new Error(c.error);
      return !c.job && c.result ? c : null;
    },
    s(600000),
    1000,
  );
  const rig = (await api(demo.url, "api/rig")).body;
  let worst = { f: 0, c: 0, centre: 0 };
  for (const cam of calibrated.result.cameras) {
    const truth = rig.cameras.find((t) => t.id === cam.id);
    const tp = truth.params;
    worst.f = Math.max(worst.f, Math.abs(cam.fx / tp.fx - 1), Math.abs(cam.fy / tp.fy - 1));
    worst.c = Math.max(worst.c, Math.abs(cam.cx - tp.cx), Math.abs(cam.cy - tp.cy));
    const d = cam.center_in_world.map((v, i) => v - truth.center_in_world[i]);
    worst.centre = Math.max(worst.centre, Math.hypot(...d));
  }
  console.log(
    `calibration: RMS ${calibrated.result.rms_px.toFixed(4)} px; worst f ${(100 * worst.f).toFixed(4)} %, c ${worst.c.toFixed(3)} px, centre ${worst.centre.toFixed(4)} mm`,
  );
  check(worst.f < 1e-3, "calibrated focal lengths within 0.1 % of the simulated rig");
  check(worst.c < 0.5, "calibrated principal points within 0.5 px");
  check(worst.centre < 0.1, "calibrated camera centres within 0.1 mm");
  const idsBefore = Math.max(...(await page.evaluate(() => window.__ocelli.drawn)).map((m) => m.id));
  const runningAtApply = (await api(demo.url, "api/status")).body.run.state;
  check(runningAtApply === "running", `the run still going when the rig is applied (${runningAtApply})`);
  await page.click("#btn-calib-apply");
  const appliedState = await waitFor(
    "applied",
    async () => {
      const c = (await api(demo.url, "api/calibration")).body;
      return c.applied ? c : null;
    },
    s(10000),
  );
  check(fs.existsSync(appliedState.applied_path), `the new rig written (${appliedState.applied_path})`);
  // The main tracks with the new rig at once: its tracks restart with IDs after the old.
  const after = await waitFor(
    "tracking with the applied rig",
    async () => {
      const d = await page.evaluate(() => window.__ocelli.drawn);
      return d.length === 3 && d.every((m) => m.id > idsBefore) ? d : null;
    },
    s(10000),
  );
  check(!!after, `tracking goes on with the applied rig (IDs ${after.map((m) => m.id).join(", ")} after ${idsBefore})`);
  await page.waitForTimeout(1500);
  await page.locator(".calib-result").scrollIntoViewIfNeeded();
  await page.locator("#right").screenshot({ path: path.join(out, "11-calibration-result.png") });

  // ---- the recording against the simulator's truth ----
  page.once("dialog", (d) => d.accept());
  await page.click("#btn-stop-run");
  await waitFor("the run to finish", async () => (await api(demo.url, "api/status")).body.run.state === "finished", s(60000), 500);
  check(true, "the run ended from the page's Stop button");
  await shot("12-finished");
  const truthRows = readCsv(fs.readFileSync(path.join(demo.outDir, "truth.csv"), "utf8"));
  const recRows = readCsv(fs.readFileSync(downloads.CSV, "utf8"));
  const truthAt = new Map();
  for (const t of truthRows) truthAt.set(`${t.frame}:${t.marker}`, t);
  // Tracker IDs are its own: each is matched to the truth marker nearest at its first row.
  const idMap = new Map();
  let maxErr = 0, compared = 0;
  for (const r of recRows) {
    if (!idMap.has(r.id)) {
      let best = null, bestD = Infinity;
      for (const t of truthRows.filter((t) => t.frame === r.frame)) {
        const d = Math.hypot(t.x_mm - r.x_mm, t.y_mm - r.y_mm, t.z_mm - r.z_mm);
        if (d < bestD) [best, bestD] = [t.marker, d];
      }
      idMap.set(r.id, best);
    }
    const t = truthAt.get(`${r.frame}:${idMap.get(r.id)}`);
    if (!t) {
      maxErr = Infinity;
      continue;
    }
    maxErr = Math.max(maxErr, Math.hypot(t.x_mm - r.x_mm, t.y_mm - r.y_mm, t.z_mm - r.z_mm));
    compared++;
  }
  console.log(`recording: ${recRows.length} rows, ${compared} compared with truth, worst ${maxErr.toFixed(4)} mm`);
  check(recRows.length >= 270 && compared === recRows.length, "every recorded row has its truth");
  check(maxErr <= 0.2, "every recorded position within 0.2 mm of the simulator's truth");
  check(new Set(idMap.values()).size === 3, "the 3 track IDs map to 3 different markers");

  check(consoleErrors.length === 0, `no console errors (${consoleErrors.join(" | ")})`);
  fs.writeFileSync(
    path.join(out, "metrics.json"),
    JSON.stringify({ latency_p50_ms: percentile(lat, 50), latency_p99_ms: percentile(lat, 99), frames: lat.length, calibration: worst, recording_max_error_mm: maxErr }, null, 2),
  );
  exitCode = failures.length ? 1 : 0;
} catch (e) {
  console.error(`FAIL ${e.stack || e}`);
  console.error(`demo log:\n${demo.log.slice(-4000)}`);
} finally {
  await browser.close();
  const code = await demo.stop();
  if (code !== 0 && code !== null) console.log(`ocelli demo exited with ${code}`);
}
if (failures.length) console.error(`${failures.length} check(s) failed:\n  ${failures.join("\n  ")}`);
console.log(`screenshots in ${out}`);
process.exit(exitCode);
