// The page's core: the WebSocket, the clock handshake and the pose messages (see uttg_collect/sources/webxr).
// Device time is performance.now() in ms: the clock of XRFrame times, so frame stamps need no conversion.
"use strict";
const uttg = (() => {
  const token = new URLSearchParams(location.search).get("token") || "";
  const statusEl = document.getElementById("status");
  const state = { ws: null, connected: false, seq: 0, sent: 0, skipped: 0, offsetMs: null, rttMs: null,
                  reconnects: 0, device: "pointer", lastError: "" };
  const MAX_BUFFERED = 16384; // bytes queued in the socket: beyond this a frame is skipped, not queued

  function show() {
    const lines = [state.connected ? "connected" : "not connected" + (state.lastError ? `: ${state.lastError}` : ""),
      `device: ${state.device}   sent: ${state.sent}   skipped: ${state.skipped}   reconnects: ${state.reconnects}`];
    if (state.rttMs !== null) lines.push(`clock offset ${state.offsetMs.toFixed(1)} ms, round trip ${state.rttMs.toFixed(1)} ms`);
    statusEl.textContent = lines.join("\n");
    statusEl.className = state.connected ? "ok" : "bad";
  }

  function onMessage(event) {
    const t1 = performance.now();
    let msg;
    try { msg = JSON.parse(event.data); } catch (e) { return; }
    if (msg.type === "ping") {
      state.ws.send(JSON.stringify({ type: "pong", id: msg.id, t1: t1, t2: performance.now() }));
      if (typeof msg.rtt_ms === "number") { state.rttMs = msg.rtt_ms; state.offsetMs = msg.offset_ms; show(); }
    }
  }

  function connect() {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    const ws = new WebSocket(`${scheme}://${location.host}/ws?token=${encodeURIComponent(token)}`);
    state.ws = ws;
    ws.onopen = () => {
      state.connected = true; state.lastError = "";
      ws.send(JSON.stringify({ type: "hello", device: state.device, ua: navigator.userAgent.slice(0, 500) }));
      show();
    };
    ws.onmessage = onMessage;
    ws.onclose = (event) => {
      if (state.connected) state.reconnects += 1;
      state.connected = false;
      state.lastError = event.reason || `closed (${event.code}), retrying`;
      show();
      setTimeout(connect, 500); // the server restarted, Wi-Fi dropped out: keep trying
    };
  }

  // One pose message per frame: time = the frame's time [ms], inputs = [{hand, p, q, clutch, grip|pinch_m}].
  function sendFrame(time, inputs) {
    const ws = state.ws;
    if (!state.connected || !inputs.length) return false;
    if (ws.bufferedAmount > MAX_BUFFERED) { state.skipped += 1; return false; }
    state.seq += 1;
    ws.send(JSON.stringify({ type: "pose", seq: state.seq, t: time, device: state.device, inputs: inputs }));
    state.sent += 1;
    if (state.sent % 30 === 0) show();
    return true;
  }

  function setDevice(device) {
    state.device = device;
    if (state.connected) state.ws.send(JSON.stringify({ type: "hello", device: device, ua: navigator.userAgent.slice(0, 500) }));
    show();
  }

  // Pointer mode (no XR device): dragging the pad moves a virtual hand 0.3 m across the pad's width.
  function pointerMode() {
    document.getElementById("pointer").hidden = false;
    const pad = document.getElementById("pad");
    const hand = { x: 0, y: 0, held: false };
    pad.addEventListener("pointerdown", (e) => { hand.held = true; pad.setPointerCapture(e.pointerId); });
    pad.addEventListener("pointerup", () => { hand.held = false; });
    pad.addEventListener("pointermove", (e) => {
      const r = pad.getBoundingClientRect();
      hand.x = 0.3 * ((e.clientX - r.left) / r.width - 0.5);
      hand.y = -0.3 * ((e.clientY - r.top) / r.width - 0.5);
    });
    const loop = (time) => {
      // screen right = XR +x, screen up = XR -z (ahead); the arm moves in its horizontal plane
      sendFrame(time, [{ hand: "none", p: [hand.x, 0, -hand.y], q: [0, 0, 0, 1], clutch: hand.held, grip: 1 }]);
      requestAnimationFrame(loop);
    };
    setDevice("pointer");
    requestAnimationFrame(loop);
  }

  show();
  connect();
  return { state, sendFrame, setDevice, pointerMode, show };
})();
