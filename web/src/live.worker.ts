// The live link's socket, off the page's main thread: a page busy drawing (a software
// renderer takes tens of ms a frame) would otherwise leave frames waiting in the socket,
// and the receive time would measure the drawing, not the link. The worker takes each
// frame as it arrives, stamps its latency (main's 3-D output -> received here), acks it
// so the server sends the next when due, and hands it to the page.
/// <reference lib="webworker" />
export {};

interface Start {
  type: "start";
  url: string;
  maxRateHz: number;
}

let socket: WebSocket | null = null;

function connect(url: string, maxRateHz: number): void {
  const ws = new WebSocket(url);
  socket = ws;
  ws.onopen = () => {
    postMessage({ type: "open" });
    // Acknowledged: the server never queues more than two unhandled frames for us, so a
    // slow link gets the newest frame rather than a backlog.
    ws.send(JSON.stringify({ type: "subscribe", max_rate_hz: maxRateHz, ack: true }));
  };
  ws.onmessage = (ev) => {
    const receivedMs = performance.timeOrigin + performance.now();
    const m = JSON.parse(ev.data as string);
    if (m.type !== "frame") return;
    ws.send('{"type":"ack"}');
    const latencyMs = m.out_wall_ns > 0 ? receivedMs - m.out_wall_ns / 1e6 : NaN;
    postMessage({ type: "frame", frame: m, latencyMs });
  };
  ws.onclose = () => {
    if (socket !== ws) return;
    postMessage({ type: "closed" });
    setTimeout(() => connect(url, maxRateHz), 1000);
  };
  ws.onerror = () => ws.close();
}

onmessage = (ev: MessageEvent<Start>) => {
  if (ev.data.type === "start" && !socket) connect(ev.data.url, ev.data.maxRateHz);
};
