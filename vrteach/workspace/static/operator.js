// The mouse/keyboard operator: keys move the hand in the table plane, raise, lower and
// turn it; holding Space closes it, the ten finger angles following a smooth 0.2 s profile
// as a real hand would. It emits vrteach-glove/1 samples at a fixed rate; each sample's t
// is the tick count over the rate, so the stream is regular whatever the page's timers do.
// The mouse: with Shift held, the hand heads for the point under the cursor (in the
// horizontal plane at its height) at the same speed as the keys.
// With a manual clock (?clock=manual, for tests) nothing ticks until tick(n) is called.

const OPEN_DEG = [6, 7, 5, 8, 6, 9, 8, 7, 9, 8];
const FIST_DEG = [72, 68, 80, 78, 84, 80, 82, 78, 80, 76];
const KEYS = {
  KeyA: "left", ArrowLeft: "left", KeyD: "right", ArrowRight: "right",
  KeyW: "away", ArrowUp: "away", KeyS: "near", ArrowDown: "near",
  KeyR: "up", PageUp: "up", KeyF: "down", PageDown: "down",
  KeyQ: "ccw", KeyE: "cw", Space: "grip",
};

export class KeyboardOperator {
  constructor({ rate = 60, speed = 150, lift = 100, turn = 60, closeTime = 0.2 } = {}) {
    this.rate = rate;
    this.speed = speed; // mm/s in the table plane
    this.lift = lift; // mm/s up and down
    this.turn = turn; // degrees/s
    this.closeTime = closeTime;
    this.held = new Set();
    this.pos = [0, 150, 200];
    this.yaw = 0;
    this.phase = 0; // 0 open … 1 closed, advancing linearly; the fingers follow smoothstep
    this.tickCount = 0;
    this.t0 = 0;
    this.listeners = [];
    this.timer = null;
    this.lastKeyAt = null;
    this.target = null;
  }

  /** Shift + mouse move: the hand's target in the table plane (``view.tablePoint``). */
  attachPointer(element, view) {
    element.addEventListener("pointermove", (e) => {
      this.target = e.shiftKey ? view.tablePoint(e.clientX, e.clientY, this.pos[2]) : null;
    });
    window.addEventListener("keyup", (e) => {
      if (e.key === "Shift") this.target = null;
    });
  }

  /** Start from a recorded sample (welcome, undo): pose, fingers, time. */
  resumeFrom(sample) {
    if (!sample) return;
    this.pos = [...sample.pos];
    const [w, , , z] = sample.rot;
    this.yaw = (2 * Math.atan2(z, w) * 180) / Math.PI;
    const mean = (a) => a.reduce((s, v) => s + v, 0) / a.length;
    const c = (mean(sample.fingers) - mean(OPEN_DEG)) / (mean(FIST_DEG) - mean(OPEN_DEG));
    this.phase = Math.min(Math.max(c, 0), 1);
    this.t0 = sample.t;
    this.tickCount = 0;
  }

  attach(target) {
    target.addEventListener("keydown", (e) => {
      const k = KEYS[e.code];
      if (!k || e.target.tagName === "INPUT") return;
      e.preventDefault();
      if (!this.held.has(k)) this.lastKeyAt = performance.now();
      this.held.add(k);
    });
    target.addEventListener("keyup", (e) => {
      const k = KEYS[e.code];
      if (k) this.held.delete(k);
    });
    window.addEventListener("blur", () => this.held.clear());
  }

  onSample(f) {
    this.listeners.push(f);
  }

  startClock() {
    const period = 1000 / this.rate;
    let next = performance.now();
    const loop = () => {
      const now = performance.now();
      // Catch up at most a few ticks after a stall; the stream stays regular either way.
      let n = 0;
      while (next <= now && n < 4) {
        this.tick(1);
        next += period;
        n += 1;
      }
      if (next <= now) next = now + period;
      this.timer = setTimeout(loop, Math.max(0, next - performance.now()));
    };
    loop();
  }

  /** Advance n ticks of 1/rate s, emitting one sample per tick. */
  tick(n = 1) {
    for (let i = 0; i < n; i++) this.step();
  }

  step() {
    const dt = 1 / this.rate;
    const h = this.held;
    const dx = (h.has("right") ? 1 : 0) - (h.has("left") ? 1 : 0);
    const dy = (h.has("away") ? 1 : 0) - (h.has("near") ? 1 : 0);
    this.pos[0] += dx * this.speed * dt;
    this.pos[1] += dy * this.speed * dt;
    if (this.target) {
      const ex = this.target[0] - this.pos[0];
      const ey = this.target[1] - this.pos[1];
      const d = Math.hypot(ex, ey);
      const step = Math.min(d, this.speed * dt);
      if (d > 1e-6) {
        this.pos[0] += (ex / d) * step;
        this.pos[1] += (ey / d) * step;
      }
    }
    this.pos[2] += ((h.has("up") ? 1 : 0) - (h.has("down") ? 1 : 0)) * this.lift * dt;
    this.pos[2] = Math.max(this.pos[2], 0);
    this.yaw += ((h.has("ccw") ? 1 : 0) - (h.has("cw") ? 1 : 0)) * this.turn * dt;
    const target = h.has("grip") ? 1 : 0;
    const stepPhase = dt / this.closeTime;
    this.phase = target > this.phase ? Math.min(1, this.phase + stepPhase) : Math.max(0, this.phase - stepPhase);
    const c = this.phase * this.phase * (3 - 2 * this.phase);
    const fingers = OPEN_DEG.map((o, j) => o + c * (FIST_DEG[j] - o));
    this.tickCount += 1;
    const half = ((this.yaw * Math.PI) / 180) / 2;
    const sample = {
      t: +(this.t0 + this.tickCount / this.rate).toFixed(4),
      pos: this.pos.map((v) => +v.toFixed(2)),
      rot: [Math.cos(half), 0, 0, Math.sin(half)],
      fingers: fingers.map((v) => +v.toFixed(2)),
    };
    for (const f of this.listeners) f(sample);
  }
}
