// The workspace page: connects to the session, draws what it says, sends the operator's
// samples. Everything decided (grasped part, collisions, commands) comes from the server.

import { Connection } from "./protocol.js";
import { WorkspaceView } from "./scene.js";
import { KeyboardOperator } from "./operator.js";
import { ArmTwin, TwinPlayer } from "./twin.js";

const params = new URLSearchParams(location.search);
const $ = (id) => document.getElementById(id);

const view = new WorkspaceView($("view"));
const conn = new Connection(params.get("token") || "", { role: params.get("role") || "control" });
let operator = null;
let epoch = 0;
let role = "watch";
let welcome = null;
let twin = null;
let player = null;
let run = null;

// What tests and benchmarks read (never used by the page itself).
const hooks = {
  view, conn, ready: false, feedbacks: 0, lastFeedback: null, events: [], errors: [], commands: [],
  runResult: null, runDone: false, keyLatencies: [],
  tick: (n) => operator && operator.tick(n),
  project: (p) => view.project(p),
  partCentre: (name) => {
    const m = view.parts.get(name);
    if (!m) return null;
    const s = m.userData.spec.size;
    return view.project([m.position.x, m.position.y, m.position.z + s[2] / 2]);
  },
  twinTip: () => (twin ? twin.tip() : null),
  seek: (x) => {
    if (!player) return;
    player.pause();
    $("play").textContent = "▶";
    player.seek(x);
  },
};
window.vrteach = hooks;

function showError(title, text) {
  $("error-title").textContent = title;
  $("error-text").textContent = text;
  $("error").hidden = false;
  hooks.errors.push({ title, text });
}
$("error-close").onclick = () => ($("error").hidden = true);

function setStatus(text, cls) {
  const s = $("status");
  s.textContent = text;
  s.className = `status ${cls}`;
}

function renderCommands(list) {
  const ol = $("commands");
  ol.replaceChildren();
  for (const c of list) addCommand(c, false);
  hooks.commands = list.map((c) => c.paper);
  $("count").textContent = String(list.length);
  $("no-commands").hidden = list.length > 0;
}

function addCommand(c, fresh = true) {
  const li = document.createElement("li");
  li.textContent = c.paper;
  li.title = `${c.text} at t = ${c.t} s`;
  if (fresh) {
    for (const old of $("commands").querySelectorAll(".new")) old.classList.remove("new");
    li.classList.add("new");
  }
  $("commands").appendChild(li);
  $("count").textContent = String($("commands").children.length);
  $("no-commands").hidden = true;
}

function flash(id, text) {
  const el = $(id);
  el.textContent = text;
  el.classList.add("flash");
  setTimeout(() => el.classList.remove("flash"), 600);
}

function showState(name) {
  const doc = welcome && welcome.automaton.states[name];
  $("state").textContent = name;
  $("state-doc").textContent = doc && doc !== name ? doc : "";
}

conn.on("_open", () => setStatus("connected", "connecting"));
conn.on("_closed", () => {
  setStatus("disconnected", "closed");
  showError("disconnected", "The workspace server is gone. Everything recorded so far is on disk; restart `vrteach workspace` and reload.");
});

conn.on("welcome", (m) => {
  welcome = m;
  role = m.role;
  epoch = m.epoch;
  setStatus(role === "control" ? "you control" : "watching", role);
  $("layout-name").textContent = m.layout.name;
  $("cell-name").textContent = m.cell || "—";
  $("run").disabled = !m.cell || role !== "control";
  showState(m.state || m.automaton.initial);
  view.setLayout(m.layout);
  view.applyScene(m.scene);
  renderCommands(m.commands);
  if (m.mode === "view") {
    startReplay(m.replay);
  } else if (role === "control" && m.source === "keyboard") {
    startOperator(m);
  }
  $("source").textContent = m.mode === "view" ? "replay" : m.source;
  hooks.ready = true;
});

function startOperator(m) {
  operator = new KeyboardOperator({ rate: m.rate_hz });
  if (m.layout.gripper) operator.pos = [...m.layout.gripper.position];
  operator.resumeFrom(m.hand);
  operator.attach(window);
  operator.attachPointer(view.renderer.domElement, view);
  operator.onSample((sample) => conn.send({ type: "sample", epoch, sample }));
  if (params.get("clock") !== "manual") operator.startClock();
}

conn.on("role", (m) => {
  role = m.role;
  setStatus(role === "control" ? "you control" : "watching", role);
  if (role === "control" && !operator && welcome && welcome.source === "keyboard") startOperator(welcome);
});

conn.on("feedback", (m) => {
  hooks.feedbacks += 1;
  hooks.lastFeedback = m;
  view.applyScene(m.scene, m.closure);
  showState(m.state);
  const g = m.scene.gripper;
  $("grip").textContent = g.holding ? `holding ${g.holding}` : m.closure > 0.5 ? "closed" : "open";
});

conn.on("event", (m) => {
  hooks.events.push(m);
  flash("sigma", `${m.paper} ${m.symbol}${m.detail ? " " + m.detail : ""}`);
});

conn.on("command", (m) => {
  hooks.commands.push(m.paper);
  addCommand(m);
});

conn.on("undone", (m) => {
  epoch = m.epoch;
  renderCommands(m.commands);
  view.applyScene(m.scene);
  showState(m.state);
  if (operator) operator.resumeFrom(m.hand);
  flash("sigma", `undo: ${m.removed}`);
});

conn.on("saved", (m) => {
  $("saved").textContent = `saved ${m.files.join(", ")} in ${m.dir}`;
  hooks.saved = m;
});

conn.on("error", (m) => {
  const title = m.in_reply_to ? `${m.in_reply_to}: ${m.code}` : m.code;
  showError(title, m.message + (m.hint ? `\n${m.hint}` : ""));
});

conn.on("run_stage", (m) => {
  const li = document.createElement("li");
  li.className = m.ok ? "ok" : "bad";
  li.innerHTML = `<b></b> <span class="faint"></span><pre></pre>`;
  li.querySelector("b").textContent = m.stage;
  li.querySelector("span").textContent = `${m.seconds} s`;
  li.querySelector("pre").textContent = m.ok ? "" : m.text;
  $("stages").appendChild(li);
});

conn.on("run_result", (m) => showRun(m));

function showRun(m, { autoplay = true } = {}) {
  run = m;
  hooks.runResult = m;
  $("run-panel").hidden = false;
  const plan = $("plan");
  plan.replaceChildren();
  if (m.order.length) {
    const h = document.createElement("h2");
    h.textContent = "Planned order";
    const ol = document.createElement("ol");
    ol.className = "order";
    for (const c of m.order) {
      const li = document.createElement("li");
      li.textContent = c;
      ol.appendChild(li);
    }
    plan.append(h, ol);
  }
  for (const r of m.reasons) {
    const d = document.createElement("div");
    d.className = "reason";
    d.textContent = r;
    plan.appendChild(d);
  }
  if (m.network.length) {
    const h = document.createElement("h2");
    h.textContent = "Constraint network";
    plan.appendChild(h);
    for (const e of m.network) {
      const d = document.createElement("div");
      d.className = "edge";
      d.textContent = `${e.before} → ${e.after} (${e.kind}): ${e.why}`;
      plan.appendChild(d);
    }
  }
  if (m.failure) {
    const d = document.createElement("div");
    d.className = "failure";
    d.textContent = `stopped at ${m.failure.stage}: ${m.failure.message}`;
    plan.appendChild(d);
    showError(`run: ${m.failure.stage}`, m.failure.message);
  }
  if (!m.frames.length) return;
  if (operator) operator.held.clear();
  view.setLayout(m.cell, { gripper: false });
  twin = new ArmTwin(m.arm);
  view.world.add(twin.root);
  view.camera.position.set(760, -760, 900);
  view.controls.target.set(120, 200, 150);
  view.controls.update();
  if (m.failure && m.failure.frame !== null) markFailure(m.frames[m.failure.frame]);
  player = new TwinPlayer(view, twin, m.frames);
  const slider = $("slider");
  slider.max = String(player.length);
  $("player").hidden = false;
  player.listeners.push((pos, frame, done) => {
    slider.value = String(pos);
    $("frame-label").textContent = `${frame.i}: ${frame.command}`;
    if (done) {
      $("play").textContent = "▶";
      hooks.runDone = true;
    }
  });
  slider.oninput = () => {
    player.pause();
    $("play").textContent = "▶";
    player.seek(Number(slider.value));
  };
  $("play").onclick = () => {
    if (player.playing) {
      player.pause();
      $("play").textContent = "▶";
    } else {
      if (player.position >= player.length) player.seek(0);
      $("play").textContent = "❚❚";
      player.play();
    }
  };
  player.seek(0);
  if (autoplay) player.play();
}

function markFailure(frame) {
  view.marker(frame.tip, 0xff3b3b);
}

function startReplay(replay) {
  // A finished run: the demonstration's frames with a time slider, and the arm's run.
  for (const id of ["undo", "save", "run"]) $(id).hidden = true;
  document.body.classList.add("view");
  setStatus("replay", "watch");
  const demo = replay.demo;
  const frames = demo.frames;
  const slider = $("demo-slider");
  slider.max = String(Math.max(frames.length - 1, 0));
  $("timeline").hidden = false;
  let timer = null;
  const seekDemo = (i) => {
    const f = frames[i];
    if (!f) return;
    slider.value = String(i);
    view.applyScene(f.scene, f.closure);
    showState(f.state);
    renderCommands(demo.commands.slice(0, f.commands));
    $("demo-time").textContent = `t = ${f.t.toFixed(2)} s`;
    const g = f.scene.gripper;
    $("grip").textContent = g.holding ? `holding ${g.holding}` : f.closure > 0.5 ? "closed" : "open";
    hooks.demoIndex = i;
  };
  const stop = () => {
    clearInterval(timer);
    timer = null;
    $("demo-play").textContent = "▶";
  };
  slider.oninput = () => {
    stop();
    seekDemo(Number(slider.value));
  };
  $("demo-play").onclick = () => {
    if (timer) return stop();
    if (Number(slider.value) >= frames.length - 1) seekDemo(0);
    $("demo-play").textContent = "❚❚";
    const dt = frames.length > 1 ? (frames[1].t - frames[0].t) * 1000 : 50;
    timer = setInterval(() => {
      const i = Number(slider.value) + 1;
      if (i >= frames.length) return stop();
      seekDemo(i);
    }, dt);
  };
  hooks.seekDemo = seekDemo;
  seekDemo(0);
  if (replay.run) {
    $("show-run").hidden = false;
    $("show-run").onclick = () => {
      stop();
      $("stages").replaceChildren();
      showRun(replay.run, { autoplay: true });
    };
  }
}

// WebXR hand tracking: an "Enter VR" button only where an immersive session is possible.
// The joints go to the server as they are; the server maps them to glove samples.
async function offerVR() {
  const { xrSupported, startXRHands } = await import("./xr-input.js");
  if (!(await xrSupported())) return;
  const button = $("enter-vr");
  button.hidden = false;
  button.onclick = async () => {
    try {
      if (operator) operator.held.clear();
      view.enterXR(welcome && welcome.xr_frame);
      await startXRHands(view.renderer, (hand) => conn.send({ type: "xr_hand", epoch, hand }), {
        onEnd: () => view.leaveXR(),
      });
    } catch (err) {
      view.leaveXR();
      showError("Enter VR", String(err));
    }
  };
}

$("undo").onclick = () => conn.send({ type: "undo" });
$("save").onclick = () => conn.send({ type: "save" });
$("run").onclick = () => {
  $("stages").replaceChildren();
  $("plan").replaceChildren();
  $("run-panel").hidden = false;
  hooks.runDone = false;
  conn.send({ type: "run" });
};
$("close-run").onclick = () => {
  $("run-panel").hidden = true;
  if (player) player.pause();
  if (twin) view.world.remove(twin.root);
  twin = null;
  if (welcome) {
    view.setLayout(welcome.layout);
    if (hooks.lastFeedback) view.applyScene(hooks.lastFeedback.scene);
    else if (welcome.mode === "view") hooks.seekDemo(Number($("demo-slider").value));
  }
};
window.addEventListener("keydown", (e) => {
  if (e.code === "Backspace" && e.target.tagName !== "INPUT") {
    e.preventDefault();
    conn.send({ type: "undo" });
  }
});
// Key press → the first drawn frame that shows the server's answer (benchmarks read it).
let keyAt = null;
let frameFor = null;
window.addEventListener("keydown", () => {
  if (keyAt === null && frameFor === null) keyAt = performance.now();
});
conn.on("feedback", (m) => {
  const p = m.scene.gripper.position;
  const q = hooks.previousPosition;
  hooks.previousPosition = p;
  if (keyAt !== null && q && (p[0] !== q[0] || p[1] !== q[1] || p[2] !== q[2])) {
    frameFor = keyAt;
    keyAt = null;
  }
});
view.onFrame.push(() => {
  if (frameFor !== null) {
    hooks.keyLatencies.push(performance.now() - frameFor);
    frameFor = null;
  }
});

conn.open();
offerVR();
