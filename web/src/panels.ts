// The side panels: nodes, parameters, recording, camera settings.
import { get, post, withToken } from "./api";
import type { Rig } from "./types";
import { el, errorText, fmt, toast } from "./util";

// ---- nodes -----------------------------------------------------------------------

export function renderNodes(root: HTMLElement, status: any): void {
  const nodes: any[] = status?.nodes ?? [];
  const run = status?.run ?? {};
  const rows: HTMLElement[] = [];
  rows.push(
    el(
      "div",
      { class: "kv-grid" },
      kv("run", run.state ?? "–"),
      kv("frame sets", String(run.frame_sets_processed ?? "–")),
      kv("rate", `${fmt(run.frame_sets_per_s, 1)} /s`),
      kv("tracking latency p50 / p99", `${fmt(run.latency_p50_ms, 2)} / ${fmt(run.latency_p99_ms, 2)} ms`, true),
      kv("incomplete sets", String(run.frame_sets_incomplete ?? 0)),
      kv("dropped sets", String(run.process_drops ?? 0)),
      kv("rejected messages", String(run.rejected_messages ?? 0)),
      kv("browsers", String(status?.server?.clients ?? "–")),
    ),
  );
  if (!nodes.length) rows.push(el("p", { class: "muted" }, "No node has registered yet."));
  for (const n of nodes) {
    const refusal = n.control_refusal
      ? el("div", { class: "refusal" }, el("b", {}, "refused: "), n.control_refusal)
      : el("div", { class: "muted small" }, `controls applied ${n.controls_applied} of ${n.controls_sent} sent`);
    const cams = el(
      "table",
      { class: "table" },
      el("tr", {}, ...["camera", "size", "fps", "frames", "dropped", "queue"].map((h) => el("th", {}, h))),
      ...(n.cameras ?? []).map((c: any) =>
        el(
          "tr",
          {},
          el("td", {}, String(c.id)),
          el("td", {}, `${c.width}×${c.height}`),
          el("td", {}, fmt(c.fps, 1)),
          el("td", {}, String(c.frames ?? "–")),
          el("td", { class: c.drops > 0 ? "warn" : "" }, String(c.drops ?? "–")),
          el("td", {}, String(c.queue_depth ?? "–")),
        ),
      ),
    );
    rows.push(
      el(
        "div",
        { class: "node-card", "data-node": String(n.node_id) },
        el(
          "div",
          { class: "node-head" },
          el("span", { class: `dot ${n.online ? "on" : "off"}` }),
          el("b", {}, `node ${n.node_id}`),
          el("span", { class: "muted" }, n.online ? "online" : "offline"),
          el("span", { class: "spacer" }),
          el("span", { class: "muted small" }, n.user ? `key ${n.user}` : ""),
        ),
        el(
          "div",
          { class: "kv-grid small" },
          kv("frame rate", `${fmt(n.fps, 1)} /s`),
          kv("last heard", `${fmt(n.last_seen_ms_ago, 0)} ms ago`),
          kv("dropped frames", String(n.drops)),
          kv("send drops", String(n.send_drops)),
          kv("rejected", String(n.rejected)),
          kv("offline periods", String(n.offline_periods)),
        ),
        refusal,
        cams,
      ),
    );
  }
  root.replaceChildren(...rows);
}

function kv(k: string, v: string, wide = false): HTMLElement {
  return el("div", { class: wide ? "kv wide" : "kv" }, el("span", { class: "k" }, k), el("span", { class: "v" }, v));
}

// ---- parameters ------------------------------------------------------------------

export class ParametersPanel {
  private inputs = new Map<string, HTMLInputElement | HTMLSelectElement>();
  private inForce: HTMLElement;
  private built = false;
  // Every tracker setting (docs/tracker-config.md) as the server has them in force.
  private settings = el("textarea", { id: "tracker-yaml", class: "yaml", spellcheck: "false", rows: "18", wrap: "off" }) as HTMLTextAreaElement;
  private settingsState = el("div", { class: "muted small", id: "tracker-yaml-state" });

  constructor(private root: HTMLElement) {
    this.inForce = el("div", { class: "kv-grid small" });
  }

  // The form shows what is in force when first built and after each apply; in between
  // it keeps what the user is typing.
  async load(fillForm = false): Promise<void> {
    const p = await get("api/parameters");
    if (!this.built) {
      this.build(p.schema);
      fillForm = true;
    }
    for (const [k, v] of Object.entries(p.values)) {
      const input = this.inputs.get(k);
      if (input && fillForm) input.value = String(v);
    }
    if (fillForm && typeof p.tracker_yaml === "string") this.settings.value = p.tracker_yaml;
    this.settingsState.textContent = p.last_change ? `last change: ${p.last_change}` : "";
    this.inForce.replaceChildren(
      ...Object.entries(p.values).map(([k, v]) => kv(k.replace("camera_stage.", ""), String(v))),
    );
  }

  private build(schema: any[]): void {
    this.built = true;
    const form = el("form", { class: "form", id: "params-form" });
    for (const s of schema) {
      let input: HTMLInputElement | HTMLSelectElement;
      if (s.type === "choice") {
        input = el("select", { name: s.name }, ...s.choices.map((c: string) => el("option", { value: c }, c)));
      } else {
        input = el("input", {
          name: s.name,
          type: "number",
          min: String(s.min),
          max: String(s.max),
          step: s.type === "integer" ? "1" : "any",
        });
      }
      this.inputs.set(s.name, input);
      form.append(
        el(
          "label",
          { class: "field" },
          el("span", { class: "name" }, s.name.replace("camera_stage.", "")),
          input,
          el("span", { class: "desc" }, s.description),
        ),
      );
    }
    const apply = el("button", { type: "submit", class: "primary", id: "btn-apply-params" }, "Apply to all nodes");
    form.append(apply);
    form.addEventListener("submit", async (ev) => {
      ev.preventDefault();
      const values: Record<string, string | number> = {};
      for (const s of schema) {
        const v = this.inputs.get(s.name)!.value;
        values[s.name] = s.type === "choice" ? v : Number(v);
      }
      try {
        await post("api/parameters", { values }, "PUT");
        toast("Parameters sent to every node");
        await this.load(true);
      } catch (e) {
        toast(errorText(e), "error");
      }
    });
    const applySettings = el("button", { class: "primary", id: "btn-apply-tracker" }, "Apply the settings");
    applySettings.addEventListener("click", async () => {
      try {
        const r = await post("api/parameters", { values: { tracker_yaml: this.settings.value } }, "PUT");
        const what = [r.sent_to_nodes ? "sent to every node" : "", r.tracker_restarted ? `3-D tracker restarted (IDs from ${r.marker_ids_from})` : ""]
          .filter(Boolean)
          .join("; ");
        toast(`Tracker settings applied${what ? ": " + what : " (nothing changed)"}`);
        await this.load(true);
      } catch (e) {
        toast(errorText(e), "error");
      }
    });
    this.root.replaceChildren(
      el("h3", {}, "Detection (camera nodes)"),
      el("p", { class: "muted small" }, "Applied live by every node between frames; the 2-D tracks go on."),
      form,
      el("h3", {}, "In force (read back from the server)"),
      this.inForce,
      el("h3", {}, "Tracker settings (every option)"),
      el(
        "p",
        { class: "muted small" },
        "Detection and 2-D tracking go to the nodes (new 2-D tracking options restart the 2-D tracks); correspondence, reconstruction and 3-D tracking restart the main's 3-D tracker, its IDs going on. Errors name the line.",
      ),
      this.settings,
      el("div", { class: "row" }, applySettings),
      this.settingsState,
    );
  }
}

// ---- recording -------------------------------------------------------------------

export class RecordingPanel {
  private list = el("div", { class: "rec-list" });
  private name = el("input", { type: "text", id: "rec-name", placeholder: "name (optional)", maxlength: "64" });
  private startBtn = el("button", { class: "primary", id: "btn-rec-start" }, "● Start");
  private stopBtn = el("button", { id: "btn-rec-stop" }, "■ Stop");
  private state = el("div", { class: "muted" });

  constructor(root: HTMLElement) {
    this.startBtn.addEventListener("click", async () => {
      try {
        const r = await post("api/recordings/start", { name: this.name.value.trim() });
        toast(`Recording ${r.name}`);
        await this.load();
      } catch (e) {
        toast(errorText(e), "error");
      }
    });
    this.stopBtn.addEventListener("click", async () => {
      try {
        const r = await post("api/recordings/stop");
        toast(`Stopped ${r.name}: ${r.rows} rows`);
        this.name.value = "";
        await this.load();
      } catch (e) {
        toast(errorText(e), "error");
      }
    });
    root.replaceChildren(
      el("h3", {}, "Record the 3-D tracks"),
      el("div", { class: "row" }, this.name, this.startBtn, this.stopBtn),
      this.state,
      el("h3", {}, "Recordings"),
      this.list,
    );
  }

  async load(): Promise<void> {
    const r = await get("api/recordings");
    const active = r.recordings.find((x: any) => x.active);
    this.state.textContent = active
      ? `Recording “${active.name}”: ${active.rows} rows, ${fmt(active.duration_s, 1)} s`
      : "Not recording.";
    this.startBtn.toggleAttribute("disabled", !!active);
    this.stopBtn.toggleAttribute("disabled", !active);
    document.getElementById("rec-indicator")!.classList.toggle("hidden", !active);
    if (!r.recordings.length) {
      this.list.replaceChildren(el("p", { class: "muted" }, "None yet."));
      return;
    }
    this.list.replaceChildren(
      el(
        "table",
        { class: "table" },
        el("tr", {}, ...["name", "rows", "length", "download"].map((h) => el("th", {}, h))),
        ...r.recordings.map((x: any) =>
          el(
            "tr",
            { "data-recording": x.name },
            el("td", {}, x.name),
            el("td", {}, String(x.rows)),
            el("td", {}, `${fmt(x.duration_s, 1)} s`),
            el(
              "td",
              { class: "downloads" },
              ...(x.active
                ? [el("span", { class: "muted" }, "recording…")]
                : (x.formats as string[]).map((f) =>
                    el("a", { href: withToken(x.downloads[f].replace(/^\//, "")), download: `${x.name}.${f}`, class: "chip" }, f.toUpperCase()),
                  )),
            ),
          ),
        ),
      ),
    );
  }
}

// ---- camera settings -------------------------------------------------------------

export class CameraSettingsPanel {
  private refusals = new Map<number, HTMLElement>();
  private cameraNode = new Map<number, number>();

  constructor(private root: HTMLElement) {}

  setRig(rig: Rig): void {
    const cards = rig.cameras.map((cam) => {
      const exposure = el("input", { type: "number", min: "1", step: "any", placeholder: "e.g. 2000", name: "exposure_us" });
      const gain = el("input", { type: "number", min: "0", max: "100", step: "any", placeholder: "e.g. 6", name: "gain_db" });
      const rate = el("input", { type: "number", min: "1", step: "any", placeholder: "e.g. 30", name: "frame_rate_hz" });
      const refusal = el("div", { class: "muted small" }, "");
      this.refusals.set(cam.id, refusal);
      const apply = el("button", { class: "primary small" }, "Apply");
      apply.addEventListener("click", async () => {
        const body: Record<string, number> = {};
        if (exposure.value) body.exposure_us = Number(exposure.value);
        if (gain.value) body.gain_db = Number(gain.value);
        if (rate.value) body.frame_rate_hz = Number(rate.value);
        try {
          const r = await post(`api/cameras/${cam.id}/settings`, body);
          toast(`Camera ${cam.id}: sent to node ${r.node_id}; its answer shows below`);
        } catch (e) {
          toast(errorText(e), "error");
        }
      });
      return el(
        "div",
        { class: "settings-card", "data-camera": String(cam.id) },
        el("div", { class: "node-head" }, el("b", {}, `camera ${cam.id}`), el("span", { class: "muted small" }, `${cam.width}×${cam.height} · ${cam.model}`)),
        el(
          "div",
          { class: "settings-grid" },
          el("label", {}, "exposure (µs)", exposure),
          el("label", {}, "gain (dB)", gain),
          el("label", {}, "frame rate (Hz)", rate),
          apply,
        ),
        refusal,
      );
    });
    this.root.replaceChildren(
      el("h3", {}, "Acquisition per camera"),
      el("p", { class: "muted small" }, "Sent to the camera's node; live cameras apply them between frames, other sources say why they cannot."),
      ...cards,
    );
  }

  update(status: any): void {
    for (const n of status?.nodes ?? []) {
      for (const c of n.cameras ?? []) this.cameraNode.set(c.id, n.node_id);
    }
    for (const [cam, elRefusal] of this.refusals) {
      const node = (status?.nodes ?? []).find((n: any) => n.node_id === this.cameraNode.get(cam));
      if (!node) {
        elRefusal.textContent = "camera not online";
        continue;
      }
      // A node reports what it refused of its last control message; it concerns this
      // camera when it names it.
      const refusal: string = node.control_refusal ?? "";
      const mine = new RegExp(`camera ${cam}\\b`).test(refusal);
      elRefusal.className = mine ? "refusal small" : "muted small";
      elRefusal.textContent = mine
        ? `node ${node.node_id} refused: ${refusal}`
        : `node ${node.node_id}: ${node.controls_applied} control messages applied`;
    }
  }
}
