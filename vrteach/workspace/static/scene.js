// The 3-D view: table with grid, parts in their colours and sizes, the virtual gripper,
// orbit/zoom camera. Units are millimetres in the teaching (table) frame, z up. The view
// draws what the server says (part poses, the held part, collision colours); it decides
// nothing.

import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

export const COLOURS = {
  red: 0xd22828, green: 0x3caa3c, blue: 0x1e6ec8, yellow: 0xe6d228, orange: 0xf07814,
  purple: 0x8c3296, black: 0x1e1e1e, brown: 0x825028, cyan: 0x28c8c8, magenta: 0xc83cc8,
  pink: 0xf08caa,
};
const FEEDBACK = { white: 0xffffff, grey: 0x808080 };
const GRIPPER = 0xff9a1f;

function material(colour) {
  return new THREE.MeshLambertMaterial({ color: colour });
}

/** A mesh group for one part, its origin at the bottom centre of the footprint. */
function partMesh(spec) {
  const [w, d, h] = spec.size;
  const colour = COLOURS[spec.color] ?? 0xaa8c5a;
  const group = new THREE.Group();
  const body = [];
  const round = spec.kind === "peg" || spec.kind === "pole";
  if (spec.inner) {
    const shape = new THREE.Shape();
    shape.absarc(0, 0, w / 2, 0, Math.PI * 2, false);
    const hole = new THREE.Path();
    hole.absarc(0, 0, spec.inner / 2, 0, Math.PI * 2, true);
    shape.holes.push(hole);
    const geo = new THREE.ExtrudeGeometry(shape, { depth: h, bevelEnabled: false, curveSegments: 40 });
    body.push(new THREE.Mesh(geo, material(colour)));
  } else if (round) {
    const geo = new THREE.CylinderGeometry(w / 2, w / 2, h, 32);
    geo.rotateX(Math.PI / 2);
    geo.translate(0, 0, h / 2);
    body.push(new THREE.Mesh(geo, material(colour)));
  } else {
    const geo = new THREE.BoxGeometry(w, d, h);
    geo.translate(0, 0, h / 2);
    body.push(new THREE.Mesh(geo, material(colour)));
  }
  for (const m of body) group.add(m);
  if (spec.bore) {
    const geo = new THREE.CircleGeometry(spec.bore / 2, 32);
    const disc = new THREE.Mesh(geo, new THREE.MeshBasicMaterial({ color: 0x111111 }));
    disc.position.z = h + 0.3;
    group.add(disc);
  }
  group.userData = { spec, body, colour };
  return group;
}

/** Grid lines every `step` mm over the table top (major lines every 100 mm). */
function tableGrid(tw, td, step) {
  const minor = [];
  const major = [];
  for (let x = -tw / 2; x <= tw / 2 + 1e-6; x += step) {
    (Math.abs(x % 100) < 1e-6 ? major : minor).push(x, 0, 0.3, x, td, 0.3);
  }
  for (let y = 0; y <= td + 1e-6; y += step) {
    (Math.abs(y % 100) < 1e-6 ? major : minor).push(-tw / 2, y, 0.3, tw / 2, y, 0.3);
  }
  const group = new THREE.Group();
  for (const [points, colour] of [[minor, 0x5f6c82], [major, 0x8d9bb3]]) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.Float32BufferAttribute(points, 3));
    group.add(new THREE.LineSegments(geo, new THREE.LineBasicMaterial({ color: colour })));
  }
  return group;
}

/** The two-finger gripper: fingers from the tool tip (z = 0) up, palm and wrist above. */
class Gripper {
  constructor(spec) {
    this.spec = spec;
    this.group = new THREE.Group();
    const [fw, fd, fl] = spec.finger;
    this.mat = material(GRIPPER);
    const fingerGeo = new THREE.BoxGeometry(fw, fd, fl);
    fingerGeo.translate(0, 0, fl / 2);
    this.left = new THREE.Mesh(fingerGeo, this.mat);
    this.right = new THREE.Mesh(fingerGeo, this.mat);
    this.palmGeo = new THREE.BoxGeometry(1, fd, 15);
    this.palmGeo.translate(0, 0, fl + 7.5);
    this.palm = new THREE.Mesh(this.palmGeo, this.mat);
    const wristGeo = new THREE.CylinderGeometry(10, 12, 45, 20);
    wristGeo.rotateX(Math.PI / 2);
    wristGeo.translate(0, 0, fl + 15 + 22.5);
    this.wrist = new THREE.Mesh(wristGeo, material(0x9aa3b2));
    const tipGeo = new THREE.SphereGeometry(2.5, 12, 8);
    this.tip = new THREE.Mesh(tipGeo, new THREE.MeshBasicMaterial({ color: 0xffffff }));
    this.group.add(this.left, this.right, this.palm, this.wrist, this.tip);
    this.setOpening(spec.opening);
  }

  setOpening(opening) {
    const [fw] = this.spec.finger;
    const half = opening / 2 + fw / 2;
    this.left.position.x = -half;
    this.right.position.x = half;
    this.palm.scale.x = opening + 2 * fw;
  }
}

function softwareRenderer() {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return true;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : "";
  gl.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(String(name));
}

export class WorkspaceView {
  constructor(container) {
    this.container = container;
    // Software rendering (no GPU: SwiftShader) pays dearly for multisampling.
    this.software = softwareRenderer();
    this.renderer = new THREE.WebGLRenderer({ antialias: !this.software, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(this.software ? 1 : Math.min(window.devicePixelRatio, 2));
    this.renderer.setSize(container.clientWidth, container.clientHeight);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x1a1f28);
    this.camera = new THREE.PerspectiveCamera(45, container.clientWidth / container.clientHeight, 5, 10000);
    this.camera.up.set(0, 0, 1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.requestRender());
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(-300, -200, 900);
    this.scene.add(sun);
    this.world = new THREE.Group();
    this.scene.add(this.world);
    this.parts = new Map();
    this.gripper = null;
    this.onFrame = [];
    this.pending = false;
    window.addEventListener("resize", () => this.resize());
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.container;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  /** Build the table, its grid and the parts of a layout (from the welcome message). */
  setLayout(layout, { gripper = true } = {}) {
    this.lastScene = null;
    this.world.clear();
    this.parts.clear();
    this.layout = layout;
    const [tw, td] = layout.table;
    const top = new THREE.Mesh(new THREE.BoxGeometry(tw, td, 20), material(0x4a5668));
    top.position.set(0, td / 2, -10.2);
    this.world.add(top);
    this.world.add(tableGrid(tw, td, 20));
    const axes = new THREE.AxesHelper(60);
    axes.position.set(-tw / 2 + 8, 8, 0.5);
    this.world.add(axes);
    for (const spec of layout.parts) {
      const mesh = partMesh(spec);
      mesh.position.set(...spec.position);
      mesh.rotation.z = THREE.MathUtils.degToRad(spec.yaw);
      this.world.add(mesh);
      this.parts.set(spec.name, mesh);
    }
    this.gripper = null;
    if (gripper && layout.gripper) {
      this.gripper = new Gripper(layout.gripper);
      this.gripper.group.position.set(...layout.gripper.position);
      this.world.add(this.gripper.group);
      // Where the hand is over the table: a spot under the tool tip and a plumb line.
      this.spot = new THREE.Mesh(new THREE.CircleGeometry(10, 24),
        new THREE.MeshBasicMaterial({ color: 0x000000, transparent: true, opacity: 0.35 }));
      this.plumb = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3(0, 0, 1)]),
        new THREE.LineBasicMaterial({ color: 0xffc27a, transparent: true, opacity: 0.6 }));
      this.world.add(this.spot, this.plumb);
      this.placeSpot(layout.gripper.position);
    }
    // Look at the parts (the panel covers the left: aim a little left of them).
    const n = Math.max(layout.parts.length, 1);
    const cx = layout.parts.reduce((a, p) => a + p.position[0], 0) / n;
    const cy = layout.parts.length ? layout.parts.reduce((a, p) => a + p.position[1], 0) / n : td / 2;
    this.controls.target.set(cx - 70, cy - 20, 20);
    this.camera.position.set(cx - 40, cy - 470, 450);
    this.controls.update();
    this.requestRender();
  }

  /** Apply a server scene: part poses, the gripper, collision colours; hand closure 0…1. */
  applyScene(scene, closure = 0) {
    // The server answers every sample; an unchanged scene needs no new frame (software
    // rendering is slow: drawing only on change keeps the hand responsive).
    const key = JSON.stringify(scene) + closure.toFixed(3);
    if (key === this.lastScene) return;
    this.lastScene = key;
    for (const p of scene.parts) {
      const mesh = this.parts.get(p.name);
      if (!mesh) continue;
      mesh.position.set(...p.position);
      mesh.rotation.z = THREE.MathUtils.degToRad(p.yaw);
    }
    const colours = scene.colours || {};
    for (const [name, mesh] of this.parts) {
      const c = colours[name];
      for (const m of mesh.userData.body) m.material.color.setHex(c ? FEEDBACK[c] : mesh.userData.colour);
    }
    if (this.gripper && scene.gripper) {
      const g = scene.gripper;
      this.gripper.group.position.set(...g.position);
      this.placeSpot(g.position);
      this.gripper.group.rotation.z = THREE.MathUtils.degToRad(g.yaw);
      const spec = this.gripper.spec;
      const shown = g.holding ? g.opening : spec.opening * (1 - 0.85 * Math.min(Math.max(closure, 0), 1));
      this.gripper.setOpening(shown);
      this.gripper.mat.color.setHex(colours.gripper ? FEEDBACK[colours.gripper] : GRIPPER);
    }
    this.requestRender();
  }

  /** In an immersive session the headset paces the frames: draw every one. The table
   * frame (mm, z up) is placed in the XR space (m, y up) as the server's XRTableFrame says:
   * its origin at `frame.origin`, its +y along XR's forward turned by `frame.yaw`. */
  enterXR(frame) {
    const origin = frame ? frame.origin : [0, 0.75, -0.2];
    const yaw = frame ? THREE.MathUtils.degToRad(frame.yaw) : 0;
    this.renderer.xr.enabled = true;
    this.world.scale.setScalar(0.001);
    this.world.rotation.set(-Math.PI / 2, yaw, 0, "YXZ");
    this.world.position.set(...origin);
    this.renderer.setAnimationLoop(() => this.render());
  }

  /** Back from an immersive session: the desk view again. */
  leaveXR() {
    this.renderer.setAnimationLoop(null);
    this.world.scale.setScalar(1);
    this.world.rotation.set(0, 0, 0);
    this.world.position.set(0, 0, 0);
    this.requestRender();
  }

  /** A marker sphere (e.g. where a run stopped) at a table-frame point. */
  marker(point, colour) {
    const m = new THREE.Mesh(new THREE.SphereGeometry(9, 20, 14), new THREE.MeshBasicMaterial({ color: colour }));
    m.position.set(...point);
    this.world.add(m);
    this.requestRender();
    return m;
  }

  placeSpot([x, y, z]) {
    this.spot.position.set(x, y, 0.6);
    this.plumb.position.set(x, y, 0.6);
    this.plumb.scale.z = Math.max(z - 0.6, 0.01);
  }

  /** The table-frame point under a screen position, on the horizontal plane at height z. */
  tablePoint(clientX, clientY, z) {
    const r = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = new THREE.Vector3();
    const plane = new THREE.Plane(new THREE.Vector3(0, 0, 1), -z);
    return ray.ray.intersectPlane(plane, hit) ? [hit.x, hit.y] : null;
  }

  /** Where a table-frame point is drawn, in CSS pixels of the canvas. */
  project(point) {
    const v = new THREE.Vector3(...point).project(this.camera);
    const r = this.renderer.domElement.getBoundingClientRect();
    return { x: r.left + ((v.x + 1) / 2) * r.width, y: r.top + ((1 - v.y) / 2) * r.height };
  }

  requestRender() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.render();
    });
  }

  render() {
    this.renderer.render(this.scene, this.camera);
    for (const f of this.onFrame) f();
  }
}
