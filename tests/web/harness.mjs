// Shared by the end-to-end test and the benchmark: start `ocelli demo` on free ports,
// launch Debian's Chromium headless through playwright-core, read CSV files.
import { spawn } from "node:child_process";
import { createRequire } from "node:module";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
// playwright-core is a dev dependency of the page (web/package.json).
const require = createRequire(path.join(here, "..", "..", "web", "package.json"));
export const { chromium } = require("playwright-core");

export function parseArgs(argv) {
  const a = {};
  for (let i = 0; i < argv.length; i++) {
    if (argv[i].startsWith("--")) a[argv[i].slice(2)] = argv[i + 1]?.startsWith("--") ? true : argv[++i];
  }
  return a;
}

// Starts the demo; resolves with { url, proc, outDir, log } once the control app listens.
// Both the control app and the cluster socket bind port 0: no free-port guess to race.
// `wrap` runs the demo under another command (e.g. taskset -c 0).
export async function startDemo({ exe, outDir, duration = 0, scenario, extra = [], wrap = [], timeoutMs = 120000 }) {
  fs.rmSync(outDir, { recursive: true, force: true });
  fs.mkdirSync(outDir, { recursive: true });
  const args = ["demo", "--port", "0", "--cluster-port", "0", "--out", outDir, "--json"];
  if (duration) args.push("--duration", String(duration));
  if (scenario) args.push("--scenario", scenario);
  args.push(...extra);
  const proc = wrap.length
    ? spawn(wrap[0], [...wrap.slice(1), exe, ...args], { stdio: ["ignore", "pipe", "pipe"] })
    : spawn(exe, args, { stdio: ["ignore", "pipe", "pipe"] });
  let log = "";
  let stdout = "";
  proc.stdout.on("data", (d) => (stdout += d));
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no control app URL within ${timeoutMs} ms:\n${log}`)), timeoutMs);
    proc.stderr.on("data", (d) => {
      log += d;
      const m = log.match(/control app(?: at|:) (http:\/\/\S+)/);
      if (m) {
        clearTimeout(timer);
        resolve(m[1]);
      }
    });
    proc.on("exit", (code) => reject(new Error(`ocelli demo exited (${code}) before listening:\n${log}`)));
  });
  return {
    url,
    proc,
    outDir,
    get log() {
      return log;
    },
    get stdout() {
      return stdout;
    },
    async stop() {
      if (proc.exitCode !== null) return proc.exitCode;
      proc.kill("SIGTERM");
      return new Promise((resolve) => proc.on("exit", (code) => resolve(code)));
    },
  };
}

// `executablePath`: another Chromium launcher (the benchmark's CPU-pinned one).
export async function launchBrowser(executablePath = process.env.OCELLI_CHROMIUM || "/usr/bin/chromium") {
  return chromium.launch({
    executablePath,
    headless: true,
    // Root in CI needs --no-sandbox; WebGL without a GPU runs on SwiftShader.
    args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
  });
}

export async function api(url, p, init = {}) {
  const r = await fetch(new URL(p, url), init);
  const text = await r.text();
  let body;
  try {
    body = JSON.parse(text);
  } catch {
    body = text;
  }
  return { status: r.status, body };
}

export async function waitFor(what, fn, timeoutMs, intervalMs = 200) {
  const until = Date.now() + timeoutMs;
  let last;
  while (Date.now() < until) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) {
      last = e;
    }
    await new Promise((r) => setTimeout(r, intervalMs));
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what} (last: ${last})`);
}

export function readCsv(text) {
  const lines = text.trim().split("\n");
  const header = lines[0].split(",");
  return lines.slice(1).map((l) => {
    const f = l.split(",");
    const row = {};
    header.forEach((h, i) => (row[h] = Number(f[i])));
    return row;
  });
}

export function percentile(values, p) {
  if (!values.length) return NaN;
  const s = [...values].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))];
}
