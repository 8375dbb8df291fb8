// WebXR adapter: reads each XRFrame's input poses and hands them to uttg.sendFrame with the frame's time.
// Phone (immersive-ar): the phone's own pose; hold the on-screen button (or the screen) to move, slider = gripper.
// Headset (immersive-vr): controllers' grip poses (squeeze = clutch, trigger = gripper) or tracked hands
// (wrist pose; thumb-middle tap toggles the clutch; thumb-index distance = gripper).
"use strict";
(() => {
  const PINCH_TOGGLE_M = 0.015; // thumb-middle distance below which a tap toggles a hand's clutch
  const hold = document.getElementById("hold");
  const grip = document.getElementById("grip");
  const touch = { held: false };
  const hands = {}; // per handedness: {engaged, touching}

  hold.addEventListener("pointerdown", (e) => { touch.held = true; hold.classList.add("engaged"); e.preventDefault(); });
  for (const ev of ["pointerup", "pointercancel", "pointerleave"]) {
    hold.addEventListener(ev, () => { touch.held = false; hold.classList.remove("engaged"); });
  }

  const vec = (p) => [p.x, p.y, p.z];
  const quat = (q) => [q.x, q.y, q.z, q.w];
  const dist = (a, b) => Math.hypot(a.x - b.x, a.y - b.y, a.z - b.z);

  function handInput(frame, source, ref) {
    const joint = (name) => frame.getJointPose(source.hand.get(name), ref);
    const wrist = joint("wrist"), thumb = joint("thumb-tip"), index = joint("index-finger-tip");
    const middle = joint("middle-finger-tip");
    if (!wrist || !thumb || !index) return null;
    const h = hands[source.handedness] || (hands[source.handedness] = { engaged: false, touching: false });
    const touching = !!middle && dist(thumb.transform.position, middle.transform.position) < PINCH_TOGGLE_M;
    if (touching && !h.touching) h.engaged = !h.engaged;
    h.touching = touching;
    return { hand: source.handedness, p: vec(wrist.transform.position), q: quat(wrist.transform.orientation),
             clutch: h.engaged, pinch_m: dist(thumb.transform.position, index.transform.position) };
  }

  function controllerInput(frame, source, ref) {
    const pose = source.gripSpace && frame.getPose(source.gripSpace, ref);
    if (!pose) return null;
    const buttons = (source.gamepad && source.gamepad.buttons) || [];
    const trigger = buttons[0] ? buttons[0].value : 0;
    const squeeze = buttons[1] ? buttons[1].pressed : false;
    return { hand: source.handedness === "left" ? "left" : "right", p: vec(pose.transform.position),
             q: quat(pose.transform.orientation), clutch: squeeze, grip: 1 - trigger };
  }

  function frameInputs(frame, ref, mode) {
    if (mode === "immersive-ar") {
      const viewer = frame.getViewerPose(ref);
      if (!viewer) return [];
      return [{ hand: "none", p: vec(viewer.transform.position), q: quat(viewer.transform.orientation),
                clutch: touch.held, grip: Number(grip.value) }];
    }
    const out = [];
    let tracked = "controllers";
    for (const source of frame.session.inputSources) {
      const item = source.hand ? handInput(frame, source, ref) : controllerInput(frame, source, ref);
      if (source.hand) tracked = "hands";
      if (item && !out.some((o) => o.hand === item.hand)) out.push(item);
    }
    if (uttg.state.device !== tracked) uttg.setDevice(tracked);
    return out;
  }

  async function start(mode) {
    const overlay = document.getElementById("overlay");
    const options = mode === "immersive-ar"
      ? { optionalFeatures: ["dom-overlay"], domOverlay: { root: overlay } }
      : { optionalFeatures: ["hand-tracking"] };
    const session = await navigator.xr.requestSession(mode, options);
    const canvas = document.getElementById("gl");
    const gl = canvas.getContext("webgl", { xrCompatible: true });
    if (!gl) throw new Error("this browser gives no WebGL context to WebXR");
    session.updateRenderState({ baseLayer: new XRWebGLLayer(session, gl) });
    const ref = await session.requestReferenceSpace("local");
    if (mode === "immersive-ar") {
      overlay.style.display = "block";
      uttg.setDevice("phone");
      // without dom-overlay, touching the screen is the clutch
      session.addEventListener("selectstart", () => { touch.held = true; });
      session.addEventListener("selectend", () => { touch.held = false; });
    }
    session.addEventListener("end", () => { overlay.style.display = "none"; touch.held = false; });
    const onFrame = (time, frame) => {
      session.requestAnimationFrame(onFrame);
      const layer = session.renderState.baseLayer;
      gl.bindFramebuffer(gl.FRAMEBUFFER, layer.framebuffer);
      gl.clearColor(0, 0, 0, mode === "immersive-ar" ? 0 : 1);
      gl.clear(gl.COLOR_BUFFER_BIT);
      uttg.sendFrame(time, frameInputs(frame, ref, mode));
    };
    session.requestAnimationFrame(onFrame);
    return session;
  }

  async function offer() {
    let any = false;
    if (navigator.xr) {
      for (const [mode, id] of [["immersive-ar", "start-ar"], ["immersive-vr", "start-vr"]]) {
        if (await navigator.xr.isSessionSupported(mode).catch(() => false)) {
          const button = document.getElementById(id);
          button.hidden = false;
          button.onclick = () => start(mode).catch((e) => { uttg.state.lastError = String(e); uttg.show(); });
          any = true;
        }
      }
    }
    if (!any) uttg.pointerMode();
  }
  window.uttgXR = { start };
  offer();
})();
