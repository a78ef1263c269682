// An avatar: a skeleton from a subscription's start message (offsets and
// channel order, BVH Euler rotations in degrees), posed by forward
// kinematics from frame values and drawn as bones (cylinders) and joints
// (spheres) in a three.js scene.
import * as THREE from './vendor/three/build/three.module.js';

const AXES = {X: 0, Y: 1, Z: 2};
const DEG = Math.PI / 180;

export class SkeletonModel {
  constructor(skeletonJson, numChannels) {
    this.joints = skeletonJson.joints.map((j) => ({
      name: j.name,
      parent: j.parent,
      offset: j.offset,
      endSite: j.end_site,
      group: j.group,
      first: j.first_channel,
      channels: j.channels.map((c) => ({axis: AXES[c[0].toUpperCase()], rotation: c.toLowerCase().endsWith('rotation')})),
    }));
    this.numChannels = numChannels;
    // Which channels are rotations (interpolated modulo 360).
    this.isRotation = new Uint8Array(numChannels);
    for (const j of this.joints) j.channels.forEach((c, k) => { this.isRotation[j.first + k] = c.rotation ? 1 : 0; });
    const rest = this.pose(new Float32Array(numChannels));
    let lo = Infinity, hi = -Infinity;
    for (const p of rest.positions) { lo = Math.min(lo, p[1]); hi = Math.max(hi, p[1]); }
    this.height = Math.max(hi - lo, 1e-3);
  }

  // World positions and rotations (row-major 3x3) of every joint, and the
  // end sites.
  pose(values) {
    const n = this.joints.length;
    const positions = new Array(n), rotations = new Array(n), ends = [];
    for (let j = 0; j < n; ++j) {
      const joint = this.joints[j];
      const t = [joint.offset[0], joint.offset[1], joint.offset[2]];
      let r = [1, 0, 0, 0, 1, 0, 0, 0, 1];
      joint.channels.forEach((c, k) => {
        const v = values[joint.first + k];
        if (c.rotation) r = mul(r, axisRotation(c.axis, v * DEG));
        else t[c.axis] += v;
      });
      if (joint.parent < 0) {
        positions[j] = t;
        rotations[j] = r;
      } else {
        const pr = rotations[joint.parent], pp = positions[joint.parent];
        const d = apply(pr, t);
        positions[j] = [pp[0] + d[0], pp[1] + d[1], pp[2] + d[2]];
        rotations[j] = mul(pr, r);
      }
      if (joint.endSite) {
        const d = apply(rotations[j], joint.endSite);
        const p = positions[j];
        ends.push({joint: j, position: [p[0] + d[0], p[1] + d[1], p[2] + d[2]]});
      }
    }
    return {positions, rotations, ends};
  }
}

function axisRotation(axis, a) {
  const c = Math.cos(a), s = Math.sin(a);
  if (axis === 0) return [1, 0, 0, 0, c, -s, 0, s, c];
  if (axis === 1) return [c, 0, s, 0, 1, 0, -s, 0, c];
  return [c, -s, 0, s, c, 0, 0, 0, 1];
}

function mul(a, b) {
  const o = new Array(9);
  for (let i = 0; i < 3; ++i) {
    for (let k = 0; k < 3; ++k) {
      o[3 * i + k] = a[3 * i] * b[k] + a[3 * i + 1] * b[3 + k] + a[3 * i + 2] * b[6 + k];
    }
  }
  return o;
}

function apply(r, v) {
  return [r[0] * v[0] + r[1] * v[1] + r[2] * v[2], r[3] * v[0] + r[4] * v[1] + r[5] * v[2], r[6] * v[0] + r[7] * v[1] + r[8] * v[2]];
}

const UP = new THREE.Vector3(0, 1, 0);
const boneGeometry = new THREE.CylinderGeometry(1, 1, 1, 10, 1).translate(0, 0.5, 0);
const jointGeometry = new THREE.SphereGeometry(1, 12, 8);

// The meshes of one avatar. `groups`: the subscribed groups (others are
// hidden: their channels carry 0).
export class AvatarMesh {
  constructor(scene, model, {color, opacity = 1, groups}) {
    this.model = model;
    this.root = new THREE.Group();
    scene.add(this.root);
    const material = new THREE.MeshLambertMaterial({color, transparent: opacity < 1, opacity, depthWrite: opacity >= 1});
    const radius = model.height * 0.012;
    this.radius = radius;
    const shown = (j) => groups.includes(model.joints[j].group);
    this.bones = [];
    model.joints.forEach((joint, j) => {
      if (joint.parent >= 0 && shown(j)) this.bones.push({from: joint.parent, to: j, mesh: new THREE.Mesh(boneGeometry, material)});
    });
    this.endBones = [];
    this.joints = [];
    model.joints.forEach((joint, j) => {
      if (!shown(j)) return;
      const mesh = new THREE.Mesh(jointGeometry, material);
      mesh.scale.setScalar(radius * (joint.parent < 0 ? 2.2 : 1.5));
      this.joints.push({index: j, mesh});
    });
    for (const b of this.bones) this.root.add(b.mesh);
    for (const j of this.joints) this.root.add(j.mesh);
    this.material = material;
    this.shownEnd = model.joints.map((_, j) => shown(j));
    this.endMeshes = new Map();
  }

  // Poses the meshes for `values`, moved by `offset` ([x, y, z]).
  update(values, offset) {
    const pose = this.model.pose(values);
    const at = (p) => new THREE.Vector3(p[0] + offset[0], p[1] + offset[1], p[2] + offset[2]);
    for (const b of this.bones) placeBone(b.mesh, at(pose.positions[b.from]), at(pose.positions[b.to]), this.radius);
    for (const j of this.joints) j.mesh.position.copy(at(pose.positions[j.index]));
    for (const e of pose.ends) {
      if (!this.shownEnd[e.joint]) continue;
      let mesh = this.endMeshes.get(e.joint);
      if (!mesh) {
        mesh = new THREE.Mesh(boneGeometry, this.material);
        this.endMeshes.set(e.joint, mesh);
        this.root.add(mesh);
      }
      placeBone(mesh, at(pose.positions[e.joint]), at(e.position), this.radius * 0.8);
    }
    this.rootPosition = at(pose.positions[0]);
  }

  dispose(scene) {
    scene.remove(this.root);
    this.material.dispose();
  }
}

function placeBone(mesh, a, b, radius) {
  const d = new THREE.Vector3().subVectors(b, a);
  const length = d.length();
  mesh.position.copy(a);
  if (length > 1e-9) mesh.quaternion.setFromUnitVectors(UP, d.divideScalar(length));
  mesh.scale.set(radius, Math.max(length, 1e-6), radius);
}

// Received frames of one subscription, sampled between frames for display
// (never changing what is measured: only the drawing is interpolated).
export class FrameBuffer {
  constructor(model, keepFrames) {
    this.model = model;
    this.keep = keepFrames;
    this.frames = [];  // {seq, values}
  }

  push(seq, values) {
    const last = this.frames[this.frames.length - 1];
    if (last && seq <= last.seq) this.frames.length = 0;  // a new subscription
    this.frames.push({seq, values});
    if (this.frames.length > this.keep) this.frames.splice(0, this.frames.length - this.keep);
  }

  get latest() { return this.frames.length ? this.frames[this.frames.length - 1].seq : null; }

  // The values at (fractional) sequence `s`: interpolated between the two
  // frames around it, rotations by their wrapped difference.
  sample(s) {
    const f = this.frames;
    if (f.length === 0) return null;
    if (s <= f[0].seq) return f[0].values;
    if (s >= f[f.length - 1].seq) return f[f.length - 1].values;
    let lo = 0, hi = f.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (f[mid].seq <= s) lo = mid; else hi = mid; }
    const a = f[lo], b = f[hi];
    const t = (s - a.seq) / (b.seq - a.seq);
    const out = new Float32Array(a.values.length);
    const rot = this.model.isRotation;
    for (let c = 0; c < out.length; ++c) {
      let d = b.values[c] - a.values[c];
      if (rot[c]) d = ((((d + 180) % 360) + 360) % 360) - 180;
      out[c] = a.values[c] + d * t;
    }
    return out;
  }
}

// Decodes a frames message (README "Web viewer": protocol 1).
export function decodeFrames(buffer) {
  const view = new DataView(buffer);
  const magic = String.fromCharCode(view.getUint8(0), view.getUint8(1), view.getUint8(2), view.getUint8(3));
  if (magic !== 'MCWF' || view.getUint16(4, true) !== 1) throw new Error('not a version 1 frames message');
  const frames = view.getUint32(8, true), channels = view.getUint32(12, true);
  const out = [];
  const valuesAt = 32 + 16 * frames;
  for (let f = 0; f < frames; ++f) {
    const seq = Number(view.getBigUint64(32 + 8 * f, true));
    const values = new Float32Array(channels);
    for (let c = 0; c < channels; ++c) values[c] = view.getFloat32(valuesAt + 4 * (f * channels + c), true);
    out.push({seq, values});
  }
  return {intra: (view.getUint16(6, true) & 1) === 1, frames: out};
}
