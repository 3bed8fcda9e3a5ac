// The control app: one page over the main's API (docs/api.md) and its live WebSocket.
import "./style.css";
import { get, liveUrl, post } from "./api";
import { CalibrationPanel } from "./calibration";
import { CameraViews } from "./cameras";
import { CameraSettingsPanel, ParametersPanel, RecordingPanel, renderNodes } from "./panels";
import { MarkerPlot } from "./plot";
import type { LiveFrame, Rig } from "./types";
import { el, errorText, fmt, toast } from "./util";
import { View3d } from "./view3d";

const $ = (id: string) => document.getElementById(id)!;

const view = new View3d($("view3d-canvas"));
const cameras = new CameraViews($("camera-grid"));

// ---- tabs ------------------------------------------------------------------------

const tabNames = ["Nodes", "Parameters", "Recording", "Calibration", "Camera settings", "Marker plot"] as const;
type Tab = (typeof tabNames)[number];
const tabBodies = new Map<Tab, HTMLElement>();
let currentTab: Tab = "Nodes";
for (const name of tabNames) {
  const id = name.toLowerCase().replace(/ /g, "-");
  const button = el("button", { class: "tab", "data-tab": id }, name);
  const body = el("div", { class: "tab-pane", id: `tab-${id}` });
  tabBodies.set(name, body);
  $("tabs").append(button);
  $("tab-body").append(body);
  button.addEventListener("click", () => selectTab(name));
}
function selectTab(name: Tab): void {
  currentTab = name;
  for (const b of $("tabs").querySelectorAll("button")) b.classList.toggle("active", b.textContent === name);
  for (const [n, body] of tabBodies) body.classList.toggle("active", n === name);
  void refreshTab();
}

const params = new ParametersPanel(tabBodies.get("Parameters")!);
const recording = new RecordingPanel(tabBodies.get("Recording")!);
const calibration = new CalibrationPanel(tabBodies.get("Calibration")!);
const settings = new CameraSettingsPanel(tabBodies.get("Camera settings")!);
const plot = new MarkerPlot(tabBodies.get("Marker plot")!);
selectTab("Nodes");

async function refreshTab(): Promise<void> {
  try {
    if (currentTab === "Parameters") await params.load();
    if (currentTab === "Recording") await recording.load();
    if (currentTab === "Calibration") await calibration.load();
  } catch (e) {
    // The panel keeps its last state; the status bar tells whether the server is there.
    console.warn(errorText(e));
  }
}

// ---- 3-D view options --------------------------------------------------------------

($("opt-trails") as HTMLInputElement).addEventListener("change", (e) => {
  view.showTrails = (e.target as HTMLInputElement).checked;
});
($("opt-frustums") as HTMLInputElement).addEventListener("change", (e) => {
  view.showFrustums = (e.target as HTMLInputElement).checked;
});
($("opt-labels") as HTMLInputElement).addEventListener("change", (e) => {
  view.showLabels = (e.target as HTMLInputElement).checked;
});
$("btn-reset-view").addEventListener("click", () => view.resetView());
let paused = false;
$("btn-pause-run").addEventListener("click", async () => {
  try {
    const r = (await post("api/run", { action: paused ? "start" : "pause" })) as { paused: boolean };
    paused = r.paused;
    showPaused();
    toast(paused ? "Tracking paused" : "Tracking resumed");
  } catch (e) {
    toast(errorText(e), "error");
  }
});
function showPaused(): void {
  $("btn-pause-run").textContent = paused ? "Start" : "Pause";
}
$("btn-stop-run").addEventListener("click", async () => {
  if (!confirm("End the run? The main writes its outputs; this page and its recordings stay available.")) return;
  try {
    await post("api/run", { action: "stop" });
    toast("Stopping the run");
  } catch (e) {
    toast(errorText(e), "error");
  }
});

// ---- live frames -----------------------------------------------------------------

// What tests and benchmarks read: frames received, their latency, display rate.
const stats = {
  framesReceived: 0,
  lastSequence: -1,
  latenciesMs: [] as number[], // main's 3-D output -> received by the page (its socket worker)
  handledLatenciesMs: [] as number[], // main's 3-D output -> handed to the 3-D view (main thread)
  wsOpen: false,
  get fps() {
    return view.fps;
  },
  get drawn() {
    return view.drawn;
  },
  get cost() {
    return view.cost;
  },
};
(window as any).__ocelli = stats;

let lastFrame: LiveFrame | null = null;
// latencyMs: main's 3-D output -> received by the page's socket worker (NaN: unknown).
function handleFrame(f: LiveFrame, latencyMs = NaN): void {
  if (Number.isFinite(latencyMs)) {
    stats.latenciesMs.push(latencyMs);
    if (stats.latenciesMs.length > 5000) stats.latenciesMs.splice(0, 1000);
    stats.handledLatenciesMs.push(performance.timeOrigin + performance.now() - f.out_wall_ns / 1e6);
    if (stats.handledLatenciesMs.length > 5000) stats.handledLatenciesMs.splice(0, 1000);
  }
  stats.framesReceived++;
  stats.lastSequence = f.sequence;
  lastFrame = f;
  view.update(f);
  plot.add(f);
}

// The socket lives in a worker (live.worker.ts): frames are received and acknowledged
// while this thread draws.
function connect(): void {
  const worker = new Worker(new URL("./live.worker.ts", import.meta.url), { type: "module" });
  worker.onmessage = (ev) => {
    const m = ev.data;
    if (m.type === "frame") handleFrame(m.frame as LiveFrame, m.latencyMs);
    else if (m.type === "open") stats.wsOpen = true;
    else if (m.type === "closed") stats.wsOpen = false;
  };
  // No more frames than this display can show.
  worker.postMessage({ type: "start", url: liveUrl(), maxRateHz: 60 });
}

// ?synthetic=N: N markers on Lissajous paths at 60 Hz, generated here instead of the
// live link (measures what the 3-D view costs, independent of the tracker).
const synthetic = Number(new URLSearchParams(location.search).get("synthetic") ?? 0);
if (synthetic > 0) {
  const t0 = performance.now();
  let seq = 0;
  setInterval(() => {
    const t = (performance.now() - t0) / 1000;
    const markers = [];
    for (let i = 0; i < synthetic; i++) {
      const a = 0.3 + (i % 7) * 0.05, b = 0.4 + (i % 5) * 0.07;
      markers.push({
        id: i,
        p: [300 * Math.sin(a * t + i), 300 * Math.sin(b * t + 2 * i), 100 + 80 * Math.sin(0.5 * t + i)] as [number, number, number],
        n_cameras: 4,
        residual_px: 0.1,
        predicted: false,
      });
    }
    handleFrame({ type: "frame", sequence: seq++, time_s: t, out_wall_ns: 0, sent_wall_ns: 0, markers });
  }, 1000 / 60);
} else {
  connect();
}

// ---- polling -----------------------------------------------------------------------

let rig: Rig | null = null;
async function loadRig(): Promise<void> {
  try {
    rig = await get<Rig>("api/rig");
    view.setRig(rig);
    cameras.setRig(rig);
    settings.setRig(rig);
  } catch (e) {
    setTimeout(loadRig, 1000);
  }
}

async function pollStatus(): Promise<void> {
  try {
    const s = await get("api/status");
    const run = s.run ?? {};
    const pill = $("run-state");
    pill.textContent = run.state ?? "–";
    // A run whose files could not be written says why where the state is shown.
    pill.title = run.error ?? "";
    if (typeof run.paused === "boolean" && run.paused !== paused) {
      paused = run.paused;
      showPaused();
    }
    pill.className = `pill ${run.state}`;
    $("m-fps").textContent = fmt(run.frame_sets_per_s, 1);
    $("m-latency").textContent = `${fmt(run.latency_p50_ms, 1)} / ${fmt(run.latency_p99_ms, 1)} ms`;
    $("rec-indicator").classList.toggle("hidden", !s.recording);
    renderNodes(tabBodies.get("Nodes")!, s);
    settings.update(s);
    if (currentTab === "Recording" || s.recording) await recording.load();
  } catch (e) {
    $("run-state").textContent = "server unreachable";
    $("run-state").className = "pill error";
  }
}

function updateBar(): void {
  $("m-markers").textContent = lastFrame ? String(lastFrame.markers.length) : "–";
  $("m-view").textContent = `${view.fps} fps`;
  const recent = stats.latenciesMs.slice(-100).sort((a, b) => a - b);
  const link = recent.length ? ` · ${fmt(recent[Math.floor(recent.length / 2)], 1)} ms` : "";
  $("m-ws").textContent = synthetic > 0 ? "synthetic" : stats.wsOpen ? `connected${link}` : "reconnecting…";
  $("m-ws").className = stats.wsOpen || synthetic > 0 ? "ok" : "warn";
  const legend = $("view3d-legend");
  const ms = lastFrame?.markers ?? [];
  legend.replaceChildren(
    el("div", { class: "small muted" }, lastFrame ? `frame ${lastFrame.sequence} · t = ${lastFrame.time_s.toFixed(2)} s` : "waiting for frames…"),
    ...ms.slice(0, 12).map((m) =>
      el(
        "div",
        { class: "legend-row" },
        el("i", { style: `background:hsl(${((m.id * 137.508) % 360).toFixed(0)},80%,60%)` }),
        el("b", {}, `ID ${m.id}`),
        ` ${m.p.map((v) => fmt(v, 1)).join(", ")} mm`,
        m.predicted ? el("span", { class: "muted" }, " (predicted)") : "",
      ),
    ),
    ms.length > 12 ? el("div", { class: "small muted" }, `+ ${ms.length - 12} more`) : "",
  );
  plot.draw(currentTab === "Marker plot");
}

void loadRig();
void pollStatus();
setInterval(pollStatus, 1000);
setInterval(() => void cameras.refresh(), 400);
setInterval(updateBar, 250);
setInterval(() => {
  if (currentTab === "Calibration" || currentTab === "Parameters") void refreshTab();
}, 1000);
