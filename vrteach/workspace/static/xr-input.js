// WebXR hand tracking for the vrteach workspace: one input source of the page.
//
// Each XR frame, for each tracked hand, the poses of the 25 WebXR hand joints
// go to a callback as {t, handedness, joints: {name: {p: [x, y, z], q: [x, y, z, w]}}}
// (metres in the renderer's XR reference space, y up); the server turns them
// into glove samples (vrteach/workspace/handjoints.py, docs/workspace-xr.md).
// The page owns the renderer: this module uses what three.js's WebXRManager
// offers through `renderer.xr` and imports nothing.

/** The 25 WebXR hand joints (XRHandJoint), in the WebXR Hand Input module's order. */
export const JOINT_NAMES = Object.freeze([
  "wrist",
  "thumb-metacarpal",
  "thumb-phalanx-proximal",
  "thumb-phalanx-distal",
  "thumb-tip",
  "index-finger-metacarpal",
  "index-finger-phalanx-proximal",
  "index-finger-phalanx-intermediate",
  "index-finger-phalanx-distal",
  "index-finger-tip",
  "middle-finger-metacarpal",
  "middle-finger-phalanx-proximal",
  "middle-finger-phalanx-intermediate",
  "middle-finger-phalanx-distal",
  "middle-finger-tip",
  "ring-finger-metacarpal",
  "ring-finger-phalanx-proximal",
  "ring-finger-phalanx-intermediate",
  "ring-finger-phalanx-distal",
  "ring-finger-tip",
  "pinky-finger-metacarpal",
  "pinky-finger-phalanx-proximal",
  "pinky-finger-phalanx-intermediate",
  "pinky-finger-phalanx-distal",
  "pinky-finger-tip",
]);

/**
 * Whether this browser can start an immersive VR session (hand input itself can
 * only be known once a session runs).
 * @returns {Promise<boolean>}
 */
export async function xrSupported() {
  const xr = globalThis.navigator?.xr;
  if (!xr || typeof xr.isSessionSupported !== "function") return false;
  try {
    return await xr.isSessionSupported("immersive-vr");
  } catch {
    return false; // e.g. blocked by a permissions policy: not usable here
  }
}

/**
 * The known joint poses of one hand in one frame (joints without a pose are left out).
 * @param {XRFrame} frame
 * @param {XRHand} hand
 * @param {XRReferenceSpace} space
 * @returns {Record<string, {p: number[], q: number[]}>}
 */
function readJoints(frame, hand, space) {
  const joints = {};
  for (const name of JOINT_NAMES) {
    const jointSpace = hand.get(name);
    const pose = jointSpace ? frame.getJointPose(jointSpace, space) : null;
    if (!pose) continue;
    const { position: p, orientation: q } = pose.transform;
    joints[name] = { p: [p.x, p.y, p.z], q: [q.x, q.y, q.z, q.w] };
  }
  return joints;
}

/**
 * Start an immersive VR session with hand tracking on three.js's renderer and
 * report the tracked hands every XR frame.
 *
 * @param {{xr: {enabled: boolean, setReferenceSpaceType: function(string): void,
 *   setSession: function(XRSession): Promise<void>, getReferenceSpace: function(): ?XRReferenceSpace}}} renderer
 *   a THREE.WebGLRenderer (its `xr` is the WebXRManager; the page keeps rendering as usual)
 * @param {function({t: number, handedness: string,
 *   joints: Record<string, {p: number[], q: number[]}>}): void} onHands
 *   called once per frame and tracked hand; `t` in seconds (the frame's time)
 * @param {{referenceSpaceType?: string, onEnd?: function(): void}} [options]
 *   `referenceSpaceType` defaults to "local-floor" (y = 0 on the floor, which the
 *   server's default table frame expects); `onEnd` runs once when the session
 *   ends, whether by `stop` or by the browser or the user
 * @returns {Promise<function(): void>} stop: ends the session and the reports
 */
export async function startXRHands(renderer, onHands, options = {}) {
  const xr = globalThis.navigator?.xr;
  if (!xr) throw new Error("WebXR is not available in this browser");
  const referenceSpaceType = options.referenceSpaceType ?? "local-floor";
  const session = await xr.requestSession("immersive-vr", {
    requiredFeatures: ["hand-tracking"],
    optionalFeatures: [referenceSpaceType],
  });
  renderer.xr.enabled = true;
  renderer.xr.setReferenceSpaceType(referenceSpaceType);
  await renderer.xr.setSession(session);

  let running = true;
  let handle = 0;
  const onFrame = (time, frame) => {
    if (!running) return;
    handle = session.requestAnimationFrame(onFrame);
    const space = renderer.xr.getReferenceSpace();
    if (!space) return;
    for (const source of session.inputSources) {
      if (!source.hand) continue;
      const joints = readJoints(frame, source.hand, space);
      if (Object.keys(joints).length === 0) continue; // hand not tracked this frame
      onHands({ t: time / 1000, handedness: source.handedness, joints });
    }
  };
  const onEnd = () => {
    running = false;
    session.removeEventListener("end", onEnd);
    if (options.onEnd) options.onEnd();
  };
  session.addEventListener("end", onEnd);
  handle = session.requestAnimationFrame(onFrame);

  return function stop() {
    if (!running) return;
    running = false;
    session.cancelAnimationFrame(handle);
    session.end().catch(() => {}); // already ending: nothing left to stop
  };
}
