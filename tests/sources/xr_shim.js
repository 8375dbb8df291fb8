// Test-only WebXR device: replaces navigator.xr and XRWebGLLayer before the page loads, so the page's real
// WebXR code (xr.js) runs on scripted frames in headless Chromium. Each frame calls window.__xrTest.frame(t)
// with the frame's time (performance.now(), as a real XRFrame's), which returns
//   {viewer: {p, q}, inputs: [{handedness, grip: {p, q}, buttons: [{value, pressed}, ...], hand: {joint: {p, q}}}]}
// Frames come every 1000 / __xrTest.rate ms.
(() => {
  const test = { rate: 72, modes: ["immersive-vr"], frame: () => ({ inputs: [] }), frames: 0, times: [] };
  window.__xrTest = test;
  const pose = (v) => v && { transform: { position: { x: v.p[0], y: v.p[1], z: v.p[2], w: 1 },
                                            orientation: { x: v.q[0], y: v.q[1], z: v.q[2], w: v.q[3] } } };
  class Space { constructor(key) { this.key = key; } }
  class Frame {
    constructor(session, time) {
      this.session = session;
      this.state = test.frame(time);
      session.inputSources = (this.state.inputs || []).map((s) => ({
        handedness: s.handedness,
        gripSpace: s.grip ? new Space(`grip:${s.handedness}`) : undefined,
        gamepad: s.buttons ? { buttons: s.buttons } : undefined,
        hand: s.hand ? new Map(Object.keys(s.hand).map((j) => [j, new Space(`joint:${s.handedness}:${j}`)])) : undefined,
      }));
    }
    find(key) {
      const [kind, handedness, joint] = key.split(":");
      const s = (this.state.inputs || []).find((i) => i.handedness === handedness);
      if (!s) return null;
      return kind === "grip" ? s.grip : s.hand && s.hand[joint];
    }
    getPose(space) { return pose(this.find(space.key)) || null; }
    getJointPose(space) { const p = pose(this.find(space.key)); return p ? { ...p, radius: 0.01 } : null; }
    getViewerPose() { return this.state.viewer ? { ...pose(this.state.viewer), views: [] } : null; }
  }
  class Session extends EventTarget {
    constructor(mode) { super(); this.mode = mode; this.renderState = { baseLayer: null }; this.inputSources = []; this.ended = false; }
    updateRenderState(s) { Object.assign(this.renderState, s); }
    async requestReferenceSpace(type) { return new Space(`ref:${type}`); }
    requestAnimationFrame(cb) {
      setTimeout(() => { if (!this.ended) { test.frames += 1; const t = performance.now(); test.times.push(t); cb(t, new Frame(this, t)); } },
                 1000 / test.rate);
      return 1;
    }
    async end() { this.ended = true; this.dispatchEvent(new Event("end")); }
  }
  Object.defineProperty(navigator, "xr", { configurable: true, value: {
    isSessionSupported: async (mode) => test.modes.includes(mode),
    requestSession: async (mode) => { test.session = new Session(mode); return test.session; },
  } });
  window.XRWebGLLayer = class { constructor() { this.framebuffer = null; } };
})();
