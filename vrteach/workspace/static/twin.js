// The RV-M1 arm twin: links drawn from the simulated controller's own joint angles
// (waist, shoulder, elbow, wrist pitch, roll) and hand state, frame by frame, with the
// cell's parts where the simulated scene put them. Kinematic chain as in
// vrteach/robot/kinematics.py: the waist turns the arm plane (forward = +y at waist 0,
// positive towards +x); shoulder, elbow and pitch turn about the plane's normal; the
// roll turns about the tool axis; the tool tip is wrist + tool along that axis.

import * as THREE from "three";

const deg = THREE.MathUtils.degToRad;

function link(length, radius, colour) {
  const geo = new THREE.CylinderGeometry(radius, radius * 0.85, length, 24);
  geo.translate(0, length / 2, 0); // along +y from the joint
  return new THREE.Mesh(geo, new THREE.MeshLambertMaterial({ color: colour }));
}

function joint(radius, colour) {
  const geo = new THREE.CylinderGeometry(radius, radius, radius * 1.6, 24);
  geo.rotateZ(Math.PI / 2); // axis along x: the pitch joints' axis
  return new THREE.Mesh(geo, new THREE.MeshLambertMaterial({ color: colour }));
}

export class ArmTwin {
  constructor(arm) {
    this.arm = arm;
    const body = 0xd9dde3;
    const dark = 0x3b4250;
    const [bx, by, bz, byaw] = arm.base;
    this.root = new THREE.Group();
    this.root.position.set(bx, by, bz);
    this.root.rotation.z = deg(byaw);
    const plinth = new THREE.Mesh(new THREE.CylinderGeometry(70, 80, 40, 32).rotateX(Math.PI / 2).translate(0, 0, 20),
      new THREE.MeshLambertMaterial({ color: dark }));
    this.root.add(plinth);
    this.waist = new THREE.Group();
    this.root.add(this.waist);
    const column = new THREE.Mesh(new THREE.CylinderGeometry(45, 55, arm.d1 - 40, 28).rotateX(Math.PI / 2)
      .translate(0, 0, 40 + (arm.d1 - 40) / 2), new THREE.MeshLambertMaterial({ color: body }));
    this.waist.add(column);
    this.shoulder = new THREE.Group();
    this.shoulder.position.z = arm.d1;
    this.waist.add(this.shoulder);
    this.shoulder.add(joint(38, dark), link(arm.a2, 30, body));
    this.elbow = new THREE.Group();
    this.elbow.position.y = arm.a2;
    this.shoulder.add(this.elbow);
    this.elbow.add(joint(28, dark), link(arm.a3, 22, body));
    this.wrist = new THREE.Group();
    this.wrist.position.y = arm.a3;
    this.elbow.add(this.wrist);
    this.wrist.add(joint(20, dark), link(arm.wrist, 16, dark));
    this.roll = new THREE.Group();
    this.wrist.add(this.roll);
    const handMat = new THREE.MeshLambertMaterial({ color: 0xff9a1f });
    const palm = new THREE.Mesh(new THREE.BoxGeometry(70, 14, 28).translate(0, arm.wrist + 7, 0), handMat);
    this.roll.add(palm);
    const fingerGeo = new THREE.BoxGeometry(10, arm.tool - 14, 20).translate(0, arm.wrist + 14 + (arm.tool - 14) / 2, 0);
    this.left = new THREE.Mesh(fingerGeo, handMat);
    this.right = new THREE.Mesh(fingerGeo, handMat);
    this.roll.add(this.left, this.right);
    this.tipMarker = new THREE.Object3D();
    this.tipMarker.position.y = arm.wrist + arm.tool;
    this.roll.add(this.tipMarker);
    this.setHand(false);
  }

  /** Joint angles in degrees [waist, shoulder, elbow, pitch, roll]. */
  setJoints(j) {
    this.waist.rotation.z = -deg(j[0]);
    this.shoulder.rotation.x = deg(j[1]);
    this.elbow.rotation.x = deg(j[2]);
    this.wrist.rotation.x = deg(j[3]);
    this.roll.rotation.y = deg(j[4]);
  }

  setHand(closed) {
    const half = closed ? 18 : 35;
    this.left.position.x = -half;
    this.right.position.x = half;
  }

  /** The tool tip in the table frame (what tests compare with the controller's pose). */
  tip() {
    this.root.updateMatrixWorld(true);
    const v = new THREE.Vector3();
    this.tipMarker.getWorldPosition(v);
    return [v.x, v.y, v.z];
  }
}

/** Plays a run's frames: joints interpolated between frames, parts as the scene had them. */
export class TwinPlayer {
  constructor(view, twin, frames, { secondsPerFrame = 0.35 } = {}) {
    this.view = view;
    this.twin = twin;
    this.frames = frames;
    this.spf = secondsPerFrame;
    this.position = 0;
    this.playing = false;
    this.listeners = [];
    this.last = null;
  }

  get length() {
    return Math.max(this.frames.length - 1, 0);
  }

  seek(x) {
    this.position = Math.min(Math.max(x, 0), this.length);
    const i = Math.floor(this.position);
    const a = this.frames[i];
    const b = this.frames[Math.min(i + 1, this.frames.length - 1)];
    const f = this.position - i;
    this.twin.setJoints(a.joints.map((v, k) => v + f * (b.joints[k] - v)));
    this.twin.setHand(f < 0.5 ? a.hand_closed : b.hand_closed);
    this.view.applyScene({ parts: (f < 1 ? a : b).parts, colours: {} });
    for (const l of this.listeners) l(this.position, f < 0.5 ? a : b);
  }

  play() {
    this.playing = true;
    this.last = null;
    const stepFrame = (now) => {
      if (!this.playing) return;
      if (this.last !== null) this.seek(this.position + (now - this.last) / 1000 / this.spf);
      this.last = now;
      if (this.position >= this.length) {
        this.playing = false;
        for (const l of this.listeners) l(this.position, this.frames[this.length], true);
        return;
      }
      requestAnimationFrame(stepFrame);
    };
    requestAnimationFrame(stepFrame);
  }

  pause() {
    this.playing = false;
  }
}
