// The skelblend viewer page's program (docs/viewer.md). `skelblend view` inlines this file, three.js and the
// motions into one HTML page; nothing is fetched. It parses every motion (its own structure check with
// line numbers, then three's BVHLoader), draws each as bones and joints in its own colour side by side,
// and plays them. A blend's sidecar adds a timeline of the id map's weights and the foot contacts.
// The contract the tests read (tests/tools/test_view.cpp, through headless Chromium's --dump-dom):
//   <body data-status="loading" | "ready" | "error: MESSAGE">
//   data-motions="NAME:JOINTS:FRAMES;..."   joints as skelblend counts them (End Sites are not joints)
//   data-frame="F"  data-pixels="width:W;height:H;background:N;m0:N;m1:N;...;contact:N" of the last render
//   data-blend="FRAMES:K:SWITCH,..." (with a sidecar)  data-contacts="JOINT,..." (contact joints found)
//   #frame=F seeks (paused); #sheet=CxR&cell=WxH draws a contact sheet of C*R frames at fixed intervals.
import * as THREE from 'three';
import { BVHLoader } from 'three/addons/loaders/BVHLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const body = document.body;
// Distinct, saturated colours far from the background and the grid, so pixels can be told apart.
const PALETTE = ['#ff5a36', '#1ec8ff', '#ffd400', '#5ee05a', '#c46bff', '#ff5fbf', '#ff9f1c', '#00e0b0'];
const BACKGROUND = '#1b1e24';
const CONTACT_COLOR = '#ffffff';
const COLOR_TOLERANCE = 12;  // per channel, for the pixel statistics (antialiasing blends only the edges)

function fail(message) {
  body.dataset.status = 'error: ' + message;
  const box = document.getElementById('error');
  box.textContent = 'skelblend viewer: ' + message;
  box.hidden = false;
}

// ---- BVH structure check ----------------------------------------------------------------------------
// three's BVHLoader logs problems and carries on (NaN offsets, missing frames); this check rejects a bad
// file with its line number first, and counts joints the way skelblend does (ROOT and JOINT; End Sites
// are not joints, while BVHLoader makes a bone named ENDSITE for each).
function checkBvh(name, text) {
  const lines = text.split(/\r\n|\n|\r/);
  let i = 0;
  const err = (msg) => new Error(`${name}: line ${i + 1}: ${msg}`);
  const next = () => {
    while (i < lines.length && lines[i].trim() === '') i++;
    if (i >= lines.length) throw new Error(`${name}: unexpected end of file`);
    return lines[i].trim().split(/\s+/);
  };
  const number = (s, what) => {
    const v = Number(s);
    if (s === undefined || s === '' || !Number.isFinite(v)) throw err(`${what}: '${s ?? ''}' is not a number`);
    return v;
  };
  let t = next();
  if (t[0] !== 'HIERARCHY') throw err(`expected HIERARCHY, got '${t[0]}'`);
  i++;
  let joints = 0, channels = 0, depth = 0, inEndSite = false, sawRoot = false;
  const positioned = [];  // per joint in file order: has position channels
  for (;;) {
    t = next();
    const key = t[0];
    if (key === 'MOTION') break;
    if (key === 'ROOT' || key === 'JOINT') {
      if ((key === 'ROOT') !== (depth === 0) || inEndSite) throw err(`unexpected ${key}`);
      if (key === 'ROOT' && sawRoot) throw err('a second ROOT');
      sawRoot = true;
      joints++;
      positioned.push(false);
    } else if (key === 'End') {
      if (depth === 0 || inEndSite) throw err('End Site outside a joint');
      inEndSite = true;
    } else if (key === '{') {
      depth++;
    } else if (key === '}') {
      if (depth === 0) throw err("unbalanced '}'");
      depth--;
      inEndSite = false;
    } else if (key === 'OFFSET') {
      if (t.length !== 4) throw err(`OFFSET needs 3 numbers, got ${t.length - 1}`);
      for (let k = 1; k < 4; k++) number(t[k], 'OFFSET');
    } else if (key === 'CHANNELS') {
      const n = number(t[1], 'CHANNELS count');
      if (!Number.isInteger(n) || n < 0 || n > 6 || t.length !== n + 2) throw err(`bad CHANNELS line`);
      for (let k = 2; k < t.length; k++)
        if (!/^[XYZ](position|rotation)$/.test(t[k])) throw err(`unknown channel '${t[k]}'`);
      if (inEndSite || joints === 0) throw err('CHANNELS outside a joint');
      if (t.slice(2).some((c) => c.endsWith('position'))) positioned[joints - 1] = true;
      channels += n;
    } else {
      throw err(`unexpected '${key}' in the hierarchy`);
    }
    i++;
  }
  if (!sawRoot) throw err('no ROOT joint before MOTION');
  if (depth !== 0) throw err(`MOTION inside an open joint (${depth} unclosed '{')`);
  i++;
  t = next();
  if (t[0] !== 'Frames:') throw err(`expected 'Frames:', got '${t[0]}'`);
  const frames = number(t[1], 'Frames');
  if (!Number.isInteger(frames) || frames < 1) throw err(`Frames must be a positive whole number, got ${t[1]}`);
  i++;
  t = next();
  if (t[0] !== 'Frame' || t[1] !== 'Time:') throw err(`expected 'Frame Time:', got '${t.join(' ')}'`);
  const frameTime = number(t[2], 'Frame Time');
  if (!(frameTime > 0)) throw err(`Frame Time must be positive, got ${t[2]}`);
  i++;
  for (let f = 0; f < frames; f++) {
    while (i < lines.length && lines[i].trim() === '') i++;
    if (i >= lines.length) throw new Error(`${name}: Frames: says ${frames}, the file has ${f} frame lines`);
    const v = lines[i].trim().split(/\s+/);
    if (v.length !== channels) throw err(`frame ${f} has ${v.length} values, the hierarchy has ${channels} channels`);
    for (const s of v) number(s, `frame ${f}`);
    i++;
  }
  while (i < lines.length && lines[i].trim() === '') i++;
  if (i < lines.length) throw err(`more frame lines than Frames: ${frames}`);
  return { joints, frames, frameTime, positioned };
}

// three's loader, with its console errors turned into a thrown error.
function loadWithThree(name, text) {
  const errors = [];
  const log = console.error;
  console.error = (...a) => errors.push(a.join(' '));
  let result;
  try {
    result = new BVHLoader().parse(text);
  } finally {
    console.error = log;
  }
  if (errors.length) throw new Error(`${name}: ${errors[0]}`);
  return result;
}

// ---- one motion: its bones, its pose per frame ------------------------------------------------------

class MotionView {
  constructor(index, entry, color) {
    this.name = entry.name;
    this.color = color;
    this.raw = !!entry.raw;
    this.quality = entry.quality ?? null;
    this.feet = entry.feet ?? [];
    this.clipFrameTime = entry.clip_frame_time ?? null;
    const info = checkBvh(entry.file, entry.bvh);
    const { skeleton, clip } = loadWithThree(entry.file, entry.bvh);
    this.bones = skeleton.bones;
    this.joints = this.bones.filter((b) => b.name !== 'ENDSITE');
    if (this.joints.length !== info.joints)
      throw new Error(`${entry.file}: three.js read ${this.joints.length} joints, the file has ${info.joints}`);
    this.jointCount = info.joints;
    this.frames = info.frames;
    this.frameTime = info.frameTime;
    // Static roots above the moving root (skelblend's loader collapses them, io/clip.h; `view` embeds how
    // many): the chain's top joints in file order. They are neither drawn nor framed.
    const statics = Math.max(0, Math.min(entry.static_roots ?? 0, this.joints.length - 1));
    this.staticJoints = this.joints.slice(0, statics);
    const isStatic = new Set(this.staticJoints);
    this.root = this.joints[statics];
    this.moving = this.bones.filter((b) => !isStatic.has(b));
    // Tracks by bone name (BVHLoader names its tracks NAME.position / NAME.quaternion); a repeated name
    // takes the bones in file order. The mixer is not used: it cannot bind names with ':' (Mixamo).
    const byName = new Map();
    for (const b of this.joints) {
      if (!byName.has(b.name)) byName.set(b.name, []);
      byName.get(b.name).push(b);
    }
    const taken = new Map();
    this.tracks = [];
    for (const track of clip.tracks) {
      const dot = track.name.lastIndexOf('.');
      const boneName = track.name.slice(0, dot), prop = track.name.slice(dot + 1);
      const key = boneName + '.' + prop;
      const n = taken.get(key) ?? 0;
      taken.set(key, n + 1);
      const bone = (byName.get(boneName) ?? [])[n];
      // BVHLoader's position tracks hold channels + OFFSET for every joint; skelblend (and most
      // exporters) read a position channel as replacing the offset (io/bvh.h), so on joints that have
      // position channels the offset comes off again: files with positions on every joint keep their
      // proportions.
      const k = this.joints.indexOf(bone);
      const offset = k >= 0 && info.positioned[k] ? bone.position.clone() : new THREE.Vector3();
      if (bone && track.values.length >= this.frames * (prop === 'quaternion' ? 4 : 3))
        this.tracks.push({ bone, prop, values: track.values, offset });
    }
    this.group = new THREE.Group();
    this.group.add(this.bones[0]);
    this.meshes = new THREE.Group();  // every mesh of this motion (hidden in the other motions' viewports)
    this.jointMat = new THREE.MeshBasicMaterial({ color });
    this.boneMat = new THREE.MeshLambertMaterial({ color });
    this.jointMeshes = [];
    this.boneMeshes = [];
    this.contactMeshes = [];
    this.footMeshes = [];
  }

  pose(frame) {
    const f = Math.max(0, Math.min(this.frames - 1, frame));
    for (const t of this.tracks) {
      if (t.prop === 'quaternion') t.bone.quaternion.fromArray(t.values, 4 * f);
      else t.bone.position.fromArray(t.values, 3 * f).sub(t.offset);
    }
    this.group.updateMatrixWorld(true);
  }

  // World positions of the moving joints (End Sites included) of the current pose.
  points() {
    return this.moving.map((b) => new THREE.Vector3().setFromMatrixPosition(b.matrixWorld));
  }

  rootPosition() {
    return new THREE.Vector3().setFromMatrixPosition(this.root.matrixWorld);
  }

  findJoint(name) {
    return this.joints.find((j) => j.name === name || j.name.endsWith(':' + name));
  }

  build(scene, jointRadius, boneRadius) {
    const sphere = new THREE.SphereGeometry(1, 16, 12);
    const cylinder = new THREE.CylinderGeometry(1, 1, 1, 10);
    const moving = new Set(this.moving);
    for (const j of this.joints) {
      if (!moving.has(j)) continue;
      const m = new THREE.Mesh(sphere, this.jointMat);
      m.scale.setScalar(jointRadius);
      this.jointMeshes.push({ bone: j, mesh: m });
      this.meshes.add(m);
    }
    // No bone from a static root: it would join the ground origin to the hips.
    for (const b of this.bones) {
      if (!b.parent || !b.parent.isBone || !moving.has(b.parent) || !moving.has(b)) continue;
      const m = new THREE.Mesh(cylinder, this.boneMat);
      this.boneMeshes.push({ bone: b, mesh: m, radius: boneRadius });
      this.meshes.add(m);
    }
    scene.add(this.meshes);
  }

  addContacts(contacts, radius) {
    const mat = new THREE.MeshBasicMaterial({ color: CONTACT_COLOR });
    const sphere = new THREE.SphereGeometry(1, 16, 12);
    contacts.joints.forEach((name, c) => {
      const bone = this.findJoint(name);
      if (!bone) return;
      const m = new THREE.Mesh(sphere, mat);
      m.scale.setScalar(radius);
      this.contactMeshes.push({ bone, mesh: m, values: contacts.values[c] });
      this.meshes.add(m);
    });
  }

  // The feet (the loader's contact joints) for the close-ups: a white sphere shows on the landing foot.
  addFeet(radius) {
    const mat = new THREE.MeshBasicMaterial({ color: CONTACT_COLOR });
    const sphere = new THREE.SphereGeometry(1, 16, 12);
    for (const f of this.feet) {
      const bone = this.findJoint(f.joint);
      if (!bone) continue;
      const m = new THREE.Mesh(sphere, mat);
      m.scale.setScalar(radius);
      m.visible = false;
      this.footMeshes.push({ name: f.joint, bone, mesh: m });
      this.meshes.add(m);
    }
  }

  // A clip frame of the loader (30 fps) as a frame of this file.
  fileFrame(clipFrame) {
    return Math.round((clipFrame * (this.clipFrameTime ?? this.frameTime)) / this.frameTime);
  }

  // Places the meshes on the posed bones.
  place(frame) {
    const a = new THREE.Vector3(), b = new THREE.Vector3(), up = new THREE.Vector3(0, 1, 0);
    for (const { bone, mesh } of this.jointMeshes) mesh.position.setFromMatrixPosition(bone.matrixWorld);
    for (const { bone, mesh, radius } of this.boneMeshes) {
      a.setFromMatrixPosition(bone.parent.matrixWorld);
      b.setFromMatrixPosition(bone.matrixWorld);
      const d = b.clone().sub(a);
      const len = d.length();
      mesh.visible = len > 1e-9;
      if (!mesh.visible) continue;
      mesh.position.copy(a).add(b).multiplyScalar(0.5);
      mesh.quaternion.setFromUnitVectors(up, d.divideScalar(len));
      mesh.scale.set(radius, len, radius);
    }
    const f = Math.max(0, Math.min(this.frames - 1, frame));
    for (const { bone, mesh, values } of this.contactMeshes) {
      mesh.position.setFromMatrixPosition(bone.matrixWorld);
      mesh.visible = f < values.length && values[f] > 0.5;
    }
    for (const { bone, mesh } of this.footMeshes) mesh.position.setFromMatrixPosition(bone.matrixWorld);
  }
}

// ---- the timeline of a blend ------------------------------------------------------------------------

function drawTimeline(ctx, x0, y0, w, blend, contacts, colorOf, frame, marks) {
  const T = blend.frames, K = blend.motions;
  const barH = 36, rowH = 8, gap = 4;
  ctx.fillStyle = '#2a2f38';
  ctx.fillRect(x0, y0, w, barH + (contacts ? contacts.joints.length * (rowH + 2) + gap : 0));
  const xOf = (t) => x0 + (t / T) * w;
  for (let t = 0; t < T; t++) {
    let y = y0 + barH;
    for (let k = 0; k < K; k++) {
      const h = blend.weights[t * K + k] * barH;
      if (h <= 0) continue;
      ctx.fillStyle = colorOf(k);
      // Whole-pixel columns: fractional ones would leave antialiased seams between frames.
      const xa = Math.floor(xOf(t)), xb = Math.max(xa + 1, Math.floor(xOf(t + 1)));
      ctx.fillRect(xa, y - h, xb - xa, h);
      y -= h;
    }
  }
  ctx.strokeStyle = '#ffffff';
  ctx.setLineDash([3, 3]);
  for (const s of blend.switches) {
    ctx.beginPath();
    ctx.moveTo(xOf(s.at) + 0.5, y0);
    ctx.lineTo(xOf(s.at) + 0.5, y0 + barH);
    ctx.stroke();
  }
  ctx.setLineDash([]);
  if (contacts) {
    contacts.joints.forEach((name, c) => {
      const y = y0 + barH + gap + c * (rowH + 2);
      ctx.fillStyle = '#3a404b';
      ctx.fillRect(x0, y, w, rowH);
      ctx.fillStyle = CONTACT_COLOR;
      const v = contacts.values[c];
      for (let t = 0; t < v.length && t < T; t++)
        if (v[t] > 0.5) ctx.fillRect(Math.floor(xOf(t)), y, Math.max(1, Math.floor(xOf(t + 1)) - Math.floor(xOf(t))), rowH);
    });
  }
  ctx.fillStyle = '#ffffff';
  for (const m of marks) ctx.fillRect(Math.round(xOf(m + 0.5)) - 1, y0, 2, barH);
  if (frame !== null) {
    ctx.fillStyle = '#ff2d2d';
    ctx.fillRect(Math.round(xOf(frame + 0.5)) - 1, y0, 3, barH);
  }
  return barH + (contacts ? gap + contacts.joints.length * (rowH + 2) : 0);
}

// ---- pixel statistics (the tests' view of the canvas) -----------------------------------------------

// '#rrggbb' as the 8-bit sRGB values the canvas holds (THREE.Color would give linear components).
function rgb(hex) {
  const v = parseInt(hex.slice(1), 16);
  return [(v >> 16) & 255, (v >> 8) & 255, v & 255];
}

// Pixels within the tolerance of each colour (the first that matches).
function colorCounts(data, count, colors) {
  const targets = colors.map(rgb);
  const counts = targets.map(() => 0);
  for (let p = 0; p < count * 4; p += 4)
    for (let k = 0; k < targets.length; k++)
      if (Math.abs(data[p] - targets[k][0]) <= COLOR_TOLERANCE && Math.abs(data[p + 1] - targets[k][1]) <= COLOR_TOLERANCE &&
          Math.abs(data[p + 2] - targets[k][2]) <= COLOR_TOLERANCE) { counts[k]++; break; }
  return counts;
}

function pixelStats(data, width, height, colors) {
  const bg = rgb(BACKGROUND), contact = rgb(CONTACT_COLOR);
  const targets = colors.map(rgb);
  const counts = targets.map(() => 0);
  let background = 0, contactCount = 0;
  const near = (p, c) =>
    Math.abs(data[p] - c[0]) <= COLOR_TOLERANCE && Math.abs(data[p + 1] - c[1]) <= COLOR_TOLERANCE &&
    Math.abs(data[p + 2] - c[2]) <= COLOR_TOLERANCE;
  for (let p = 0; p < width * height * 4; p += 4) {
    if (near(p, bg)) background++;
    else if (near(p, contact)) contactCount++;
    else for (let k = 0; k < targets.length; k++) if (near(p, targets[k])) { counts[k]++; break; }
  }
  const parts = [`width:${width}`, `height:${height}`, `background:${background}`];
  counts.forEach((n, k) => parts.push(`m${k}:${n}`));
  parts.push(`contact:${contactCount}`);
  return parts.join(';');
}

// ---- framing -------------------------------------------------------------------------------------------

const FOV = 40;
const FIT_MARGIN = 1.12;  // the box's half-extents times this fill the view: room for the joint spheres
const DEFAULT_DIR = new THREE.Vector3(0.3, 0.18, 1).normalize();
const FEET_DIR = new THREE.Vector3(1, 0.3, 0.45).normalize();
const ORBIT_BASE = 10;  // the orbit proxy's distance at zoom 1

// Puts `camera` on the line from the box's centre along `dir`, at the nearest distance from which all
// eight corners project inside the view, so every point in the box does (projection keeps convexity).
function fitCamera(camera, box, dir, aspect, zoom = 1) {
  camera.fov = FOV;
  camera.aspect = aspect;
  const c = box.getCenter(new THREE.Vector3());
  const w = dir.clone().normalize();
  const u = new THREE.Vector3(0, 1, 0).cross(w);
  if (u.lengthSq() < 1e-12) u.set(1, 0, 0);
  u.normalize();
  const v = w.clone().cross(u);
  const tanV = Math.tan((FOV / 2) * Math.PI / 180), tanH = tanV * aspect;
  let d = 1e-3;
  const q = new THREE.Vector3();
  for (let k = 0; k < 8; k++) {
    q.set(k & 1 ? box.max.x : box.min.x, k & 2 ? box.max.y : box.min.y, k & 4 ? box.max.z : box.min.z).sub(c);
    const z = q.dot(w);
    d = Math.max(d, z + (Math.abs(q.dot(u)) * FIT_MARGIN) / tanH, z + (Math.abs(q.dot(v)) * FIT_MARGIN) / tanV);
  }
  d *= zoom;
  camera.position.copy(c).addScaledVector(w, d);
  camera.up.set(0, 1, 0);
  camera.lookAt(c);
  const size = box.getSize(q).length();
  camera.near = Math.max(d * 0.01, d - 2 * size);
  camera.far = d + 2 * size + 200;
  camera.updateProjectionMatrix();
  camera.updateMatrixWorld(true);
}

// The screen box (pixels, y down, in the viewport's frame) of points seen by `camera`.
function screenBox(points, camera, vw, vh) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const p of points) {
    const n = p.clone().project(camera);
    const x = ((n.x + 1) / 2) * vw, y = ((1 - n.y) / 2) * vh;
    x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
  }
  return [x0, y0, x1, y1].map((a) => Math.round(a * 10) / 10);
}

// ---- the quality plot of a blend ----------------------------------------------------------------------

const Q_ROW = 44, Q_MARK = 10;
const JERK_COLOR = '#ff2020', SLIDE_COLOR = '#ffffff';
const qualityHeight = (n) => 3 * Q_ROW + n * Q_MARK + 4;

// The frames of a motion's marks: jerk over the sources' 99th percentile, a contact foot that slides.
function qualityMarks(m) {
  const slide = new Set();
  for (const f of m.quality.feet) for (const t of f.slide_marks) slide.add(t);
  return { jerk: m.quality.jerk_marks, slide: [...slide].sort((a, b) => a - b) };
}

// The eval's curves of each motion with quality data (model/eval/kinematic_metrics.h, computed by skelblend and
// embedded), in the motions' colours over the page's frame axis; under them one row of marks per motion.
function drawQuality(ctx, x0, y0, w, shown, frames, frameTime, meta, cursor) {
  const rows = [['L2 velocity, mm/frame', 'velocity'], ['L2 acceleration, mm/frame', 'acceleration'],
    ['peak jerk, mm/frame\u00b3 (dashed: sources\u2019 99th percentile)', 'jerk']];
  // A curve's sample i is at time i x its frame time; the axis is the page's frames (frameTime each).
  const xOf = (m, i) => x0 + ((i * m.quality.frame_time) / frameTime + 0.5) / frames * w;
  ctx.fillStyle = '#20242c';
  ctx.fillRect(x0, y0, w, qualityHeight(shown.length));
  rows.forEach(([label, key], r) => {
    const y = y0 + r * Q_ROW;
    let max = 1e-12;
    for (const m of shown) for (const v of m.quality[key]) max = Math.max(max, v);
    if (key === 'jerk' && meta && meta.jerk_p99 !== null) max = Math.max(max, meta.jerk_p99 * 1.1);
    const yOf = (v) => y + Q_ROW - 3 - (v / max) * (Q_ROW - 18);
    ctx.strokeStyle = '#3a404b';
    ctx.strokeRect(x0 + 0.5, y + 0.5, w - 1, Q_ROW - 1);
    for (const m of shown) {
      ctx.strokeStyle = m.color;
      ctx.beginPath();
      m.quality[key].forEach((v, i) => (i ? ctx.lineTo(xOf(m, i), yOf(v)) : ctx.moveTo(xOf(m, i), yOf(v))));
      ctx.stroke();
    }
    if (key === 'jerk' && meta && meta.jerk_p99 !== null) {
      ctx.strokeStyle = JERK_COLOR;
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      ctx.moveTo(x0, Math.round(yOf(meta.jerk_p99)) + 0.5);
      ctx.lineTo(x0 + w, Math.round(yOf(meta.jerk_p99)) + 0.5);
      ctx.stroke();
      ctx.setLineDash([]);
    }
    ctx.fillStyle = '#aab';
    ctx.font = '11px sans-serif';
    ctx.fillText(`${label}  (max ${(max * 1000).toPrecision(3)})`, x0 + 6, y + 12);
  });
  shown.forEach((m, k) => {
    const y = y0 + 3 * Q_ROW + 2 + k * Q_MARK;
    ctx.fillStyle = '#2a2f38';
    ctx.fillRect(x0, y, w, Q_MARK - 2);
    ctx.fillStyle = m.color;
    ctx.fillRect(x0, y, 4, Q_MARK - 2);
    const marks = qualityMarks(m);
    const tick = Math.max(1, Math.floor(w / frames));
    ctx.fillStyle = SLIDE_COLOR;
    for (const t of marks.slide) ctx.fillRect(Math.floor(xOf(m, t) - tick / 2), y + (Q_MARK - 2) / 2, tick, (Q_MARK - 2) / 2);
    ctx.fillStyle = JERK_COLOR;
    for (const t of marks.jerk) ctx.fillRect(Math.floor(xOf(m, t) - tick / 2), y, tick, (Q_MARK - 2) / 2);
  });
  if (cursor !== null) {
    ctx.fillStyle = '#ff2d2d';
    ctx.fillRect(Math.round(x0 + ((cursor + 0.5) / frames) * w) - 1, y0, 2, 3 * Q_ROW);
  }
}

// ---- the page ---------------------------------------------------------------------------------------

function parseHash() {
  const h = {};
  for (const part of location.hash.replace(/^#/, '').split('&')) {
    const [k, v] = part.split('=');
    if (k) h[k] = decodeURIComponent(v ?? '');
  }
  const pair = (s, a, b) => {
    const m = /^(\d+)x(\d+)$/.exec(s ?? '');
    return m ? [Math.max(1, +m[1]), Math.max(1, +m[2])] : [a, b];
  };
  return {
    frame: h.frame !== undefined && /^\d+$/.test(h.frame) ? +h.frame : null,
    sheet: h.sheet !== undefined ? pair(h.sheet, 4, 2) : null,
    cell: pair(h.cell, 320, 240),
    size: h.size !== undefined ? pair(h.size, 1280, 720) : null,
    layout: ['row', 'split'].includes(h.layout) ? h.layout : 'auto',
    follow: h.follow ?? null,
    closeup: h.closeup ?? null,
    raw: h.raw === '1',
  };
}

function main() {
  const data = JSON.parse(document.getElementById('skelblend-data').textContent);
  const hash = parseHash();
  const hasRaw = data.motions.some((e) => e.raw);
  const entries = data.motions.filter((e) => !e.raw || hash.raw);
  const motions = entries.map((m, i) => new MotionView(i, m, PALETTE[i % PALETTE.length]));
  body.dataset.motions = motions.map((m) => `${m.name}:${m.jointCount}:${m.frames}`).join(';');
  body.dataset.staticRoots = motions.map((m) => `${m.name}:${m.staticJoints.map((j) => j.name).join(',')}`).join(';');
  const blend = data.blend, contacts = data.contacts;
  // Timeline colour of trained motion k: the page motion of that name when one is shown, else the next
  // palette colours after the page's own.
  const colorOf = (k) => {
    const shown = motions.findIndex((m) => blend && m.name === blend.names[k]);
    return shown >= 0 ? motions[shown].color : PALETTE[(motions.length + k) % PALETTE.length];
  };

  // Each motion's pose box: its moving joints over the clip (sampled), horizontally relative to its moving
  // root. Files come in centimetres, metres or inches: each motion is scaled to unit height (the box's),
  // so they stand side by side at one size.
  const height = 1;
  let width = 0;
  const size = new THREE.Vector3();
  motions.forEach((m) => {
    const box = new THREE.Box3();
    const step = Math.max(1, Math.floor(m.frames / 240));
    for (let f = 0; ; f = Math.min(f + step, m.frames - 1)) {
      m.pose(f);
      const r = m.rootPosition();
      for (const p of m.points()) box.expandByPoint(p.set(p.x - r.x, p.y, p.z - r.z));
      if (f === m.frames - 1) break;
    }
    m.pose(0);
    m.start = m.rootPosition();
    box.getSize(size);
    const s = size.y > 1e-9 ? 1 / size.y : 1;
    m.scale = s;
    m.group.scale.setScalar(s);
    box.min.multiplyScalar(s);
    box.max.multiplyScalar(s);
    m.poseBox = box;
    m.start.multiplyScalar(s);
    box.getSize(size);
    width = Math.max(width, size.x, size.z);
  });
  // A clip whose pose box is wide (arms out, a lying pose) gets room, but never more than two heights.
  width = Math.min(width, 2 * height);
  const spacing = Math.max(width * 1.3, height * 0.8);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(BACKGROUND);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.5));
  let floor = Infinity;
  motions.forEach((m, i) => {
    // Every motion starts on the row at its offset (its own start position taken off).
    m.offset = (i - (motions.length - 1) / 2) * spacing;
    m.group.position.set(m.offset - m.start.x, 0, -m.start.z);
    scene.add(m.group);
    m.build(scene, height * 0.022, height * 0.011);
    floor = Math.min(floor, m.poseBox.min.y);
  });
  if (contacts && motions.length && !motions[0].raw) motions[0].addContacts(contacts, height * 0.04);
  motions[0].addFeet(height * 0.035);
  if (blend) body.dataset.blend = `${blend.frames}:${blend.motions}:${blend.switches.map((s) => s.at).join(',')}`;
  if (contacts) body.dataset.contacts = motions[0].contactMeshes.map((c) => c.bone.name).join(',');

  // One clock: the page's frames are the first motion's (the output, whose timeline and marks they index);
  // every other motion shows its frame nearest the same time, so a clip of another rate (a 120 fps source
  // beside a 30 fps blend) plays at its own speed, and a shorter motion holds its last frame.
  const frameTime = motions[0].frameTime;
  const ownFrame = (m, f) => Math.round((f * frameTime) / m.frameTime);
  const frames = Math.max(...motions.map((m) => Math.round(((m.frames - 1) * m.frameTime) / frameTime) + 1));
  const poseAll = (f) => motions.forEach((m) => { const g = ownFrame(m, f); m.pose(g); m.place(g); });
  // Where the motions go: the roots over sampled frames (a shorter motion holds its last frame). They
  // drift apart when two roots' offset changes by more than a body height from the start's.
  const samples = Array.from({ length: Math.min(frames, 120) }, (_, k) =>
    Math.round((k * (frames - 1)) / Math.max(1, Math.min(frames, 120) - 1)));
  const travel = new THREE.Box3();
  const roots = samples.map((f) => {
    poseAll(f);
    return motions.map((m) => {
      const r = m.rootPosition();
      travel.union(m.poseBox.clone().translate(new THREE.Vector3(r.x, 0, r.z)));
      return r;
    });
  });
  let drift = 0;
  for (const rs of roots)
    for (let i = 0; i < motions.length; i++)
      for (let j = 0; j < i; j++) {
        const dx = rs[i].x - rs[j].x - (roots[0][i].x - roots[0][j].x);
        const dz = rs[i].z - rs[j].z - (roots[0][i].z - roots[0][j].z);
        drift = Math.max(drift, Math.hypot(dx, dz));
      }
  body.dataset.drift = drift.toFixed(3);
  const center = travel.getCenter(new THREE.Vector3());
  travel.getSize(size);
  const extent = Math.ceil(Math.max(size.x, size.z) + 4);
  const grid = new THREE.GridHelper(extent, Math.min(400, extent * 2), 0x5a606b, 0x3a3f48);
  grid.position.set(center.x, floor, center.z);
  scene.add(grid);

  // The camera modes: `row` (one view of all, following their mean), `split` (each motion in its own
  // viewport, tracked), `follow:NAME` (one view tracking NAME, framing the row at the start offsets) and
  // `closeup:NAME` (NAME's body fills the view). `auto` splits when the motions drift apart.
  const byName = (n) => motions.findIndex((m) => m.name === n);
  const modeOf = (h) => {
    if (h.closeup !== null && byName(h.closeup) >= 0) return { kind: 'closeup', focus: byName(h.closeup) };
    if (h.follow !== null && byName(h.follow) >= 0) return { kind: 'follow', focus: byName(h.follow) };
    if (h.layout === 'split' || (h.layout === 'auto' && motions.length > 1 && drift > height))
      return { kind: 'split' };
    return { kind: 'row' };
  };
  const modeName = (mode) => mode.kind + (mode.focus !== undefined ? ':' + motions[mode.focus].name : '');
  const all = motions.map((_, i) => i);
  const at = (i, r) => motions[i].poseBox.clone().translate(new THREE.Vector3(r.x, 0, r.z));
  // The viewports of a W x H canvas for a mode; box() is read after poseAll of the frame.
  const viewports = (mode, W, H) => {
    if (mode.kind === 'split')
      return motions.map((m, i) => {
        const x = Math.round((i * W) / motions.length), x1 = Math.round(((i + 1) * W) / motions.length);
        return { x, y: 0, w: x1 - x, h: H, show: [i], box: () => at(i, m.rootPosition()) };
      });
    const vp = { x: 0, y: 0, w: W, h: H, show: all };
    if (mode.kind === 'row') vp.box = () => all.reduce((b, i) => b.union(at(i, motions[i].rootPosition())), new THREE.Box3());
    if (mode.kind === 'follow')
      vp.box = () => {
        const r = motions[mode.focus].rootPosition();
        return all.reduce((b, i) => b.union(at(i, r.clone().setX(r.x + motions[i].offset - motions[mode.focus].offset))),
          new THREE.Box3());
      };
    if (mode.kind === 'closeup') vp.box = () => new THREE.Box3().setFromPoints(motions[mode.focus].points());
    return [vp];
  };

  const canvas = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  const camera = new THREE.PerspectiveCamera(FOV, 16 / 9, 0.01, 1000);
  // Renders the viewports; `after(vp)` runs with the viewport's camera still set (for measuring).
  const renderViews = (views, H, dir, zoom, after) => {
    renderer.setScissorTest(true);
    for (const vp of views) {
      motions.forEach((m, i) => { m.meshes.visible = vp.show.includes(i); });
      fitCamera(camera, vp.box(), dir, vp.w / vp.h, zoom);
      renderer.setViewport(vp.x, H - vp.y - vp.h, vp.w, vp.h);
      renderer.setScissor(vp.x, H - vp.y - vp.h, vp.w, vp.h);
      renderer.render(scene, camera);
      if (after) after(vp);
    }
    renderer.setScissorTest(false);
    motions.forEach((m) => { m.meshes.visible = true; });
  };
  const colors = motions.map((m) => m.color);
  const shownQuality = motions.filter((m) => m.quality);
  if (shownQuality.length) {
    body.dataset.quality = shownQuality.map((m) => {
      const k = qualityMarks(m);
      return `${m.name}:jerk=${k.jerk.join(',')}:slide=${k.slide.join(',')}`;
    }).join(';');
    body.dataset.qualityP99 = data.quality && data.quality.jerk_p99 !== null ? String(data.quality.jerk_p99) : 'none';
  }

  // The feet's close-ups: frames where a foot of the first motion lands, picked evenly.
  const landings = [];
  for (const f of motions[0].feet) for (const t of f.starts) landings.push({ frame: motions[0].fileFrame(t), joint: f.joint });
  landings.sort((a, b) => a.frame - b.frame || (a.joint < b.joint ? -1 : 1));
  const feetBox = () => {
    const m = motions[0], pts = [];
    for (const { bone } of m.footMeshes) {
      pts.push(new THREE.Vector3().setFromMatrixPosition(bone.matrixWorld));
      if (bone.parent && bone.parent.isBone) pts.push(new THREE.Vector3().setFromMatrixPosition(bone.parent.matrixWorld));
    }
    const b = new THREE.Box3().setFromPoints(pts), c = b.getCenter(new THREE.Vector3());
    b.getSize(size);
    const half = new THREE.Vector3(Math.max(size.x, 0.3 * height), Math.max(size.y, 0.2 * height), Math.max(size.z, 0.3 * height)).multiplyScalar(0.55);
    return new THREE.Box3(c.clone().sub(half), c.clone().add(half));
  };

  if (hash.sheet) {
    // Contact sheet: C x R frames at fixed intervals, each cell labelled; a row of the feet's close-ups at
    // landings; the timeline and the quality plot underneath.
    document.getElementById('app').hidden = true;
    const [C, R] = hash.sheet;
    const mode = modeOf(hash);
    const n = C * R;
    const picks = Array.from({ length: n }, (_, i) => (n === 1 ? 0 : Math.round((i * (frames - 1)) / (n - 1))));
    const feetPicks = landings.length === 0 ? [] : Array.from({ length: Math.min(C, landings.length) }, (_, i) =>
      landings[Math.min(C, landings.length) === 1 ? 0 : Math.round((i * (landings.length - 1)) / (Math.min(C, landings.length) - 1))]);
    const feetRows = feetPicks.length ? 1 : 0;
    const timelineH = blend ? 40 + (contacts ? contacts.joints.length * 10 + 4 : 0) + 8 : 0;
    const qualityH = shownQuality.length ? qualityHeight(shownQuality.length) + 8 : 0;
    let [W, H] = hash.cell, SW, SH;
    if (hash.size) {
      [SW, SH] = hash.size;
      W = Math.floor(SW / C);
      H = Math.floor((SH - timelineH - qualityH) / (R + feetRows));
      if (W < 48 || H < 48)
        throw new Error(`a sheet of ${SW}x${SH} px has no room for ${C} x ${R + feetRows} cells of at least 48x48 px ` +
          `(${timelineH + qualityH} px go to the plots)`);
    } else {
      SW = C * W;
      SH = (R + feetRows) * H + timelineH + qualityH;
    }
    renderer.setSize(W, H, false);
    const sheet = document.getElementById('sheet');
    sheet.width = SW;
    sheet.height = SH;
    sheet.hidden = false;
    const ctx = sheet.getContext('2d', { willReadFrequently: true });
    ctx.fillStyle = BACKGROUND;
    ctx.fillRect(0, 0, SW, SH);
    const cells = [], cellPixels = [];
    const label = (text, x, y) => {
      ctx.fillStyle = '#e8e8e8';
      ctx.font = '13px sans-serif';
      ctx.fillText(text, x + 8, y + 18);
    };
    picks.forEach((f, i) => {
      poseAll(f);
      const boxes = [];
      renderViews(viewports(mode, W, H), H, DEFAULT_DIR, 1, (vp) => {
        for (const k of vp.show)
          boxes.push(`m${k}@${vp.x},${vp.y},${vp.w},${vp.h}:${screenBox(motions[k].points(), camera, vp.w, vp.h).join(',')}`);
      });
      const x = (i % C) * W, y = Math.floor(i / C) * H;
      ctx.drawImage(renderer.domElement, x, y);
      cellPixels.push(colorCounts(ctx.getImageData(x, y, W, H).data, W * H, colors).map((c, k) => `m${k}:${c}`).join(','));
      cells.push(boxes.join(' '));
      label(`frame ${f}`, x, y);
      ctx.strokeStyle = '#000000';
      ctx.strokeRect(x + 0.5, y + 0.5, W - 1, H - 1);
      if (mode.kind === 'split')
        for (let k = 1; k < motions.length; k++) {
          const vx = x + Math.round((k * W) / motions.length);
          ctx.fillStyle = '#000000';
          ctx.fillRect(vx, y, 1, H);
        }
    });
    feetPicks.forEach(({ frame, joint }, i) => {
      poseAll(frame);
      const m = motions[0];
      for (const fm of m.footMeshes) fm.mesh.visible = fm.name === joint;
      renderViews([{ x: 0, y: 0, w: W, h: H, show: [0], box: feetBox }], H, FEET_DIR, 1);
      for (const fm of m.footMeshes) fm.mesh.visible = false;
      const x = i * W, y = R * H;
      ctx.drawImage(renderer.domElement, x, y);
      label(`feet, frame ${frame}: ${joint} lands`, x, y);
      ctx.strokeStyle = '#000000';
      ctx.strokeRect(x + 0.5, y + 0.5, W - 1, H - 1);
    });
    let y = (R + feetRows) * H + 4;
    if (blend) {
      drawTimeline(ctx, 0, y, SW, blend, contacts, colorOf, null, picks);
      y += timelineH;
    }
    if (shownQuality.length) drawQuality(ctx, 0, y, SW, shownQuality, frames, frameTime, data.quality, null);
    body.dataset.frame = picks.join(',');
    body.dataset.feet = feetPicks.map((p) => p.frame).join(',');
    body.dataset.layout = modeName(mode);
    body.dataset.cell = `${W}x${H}`;
    body.dataset.cells = cells.join(';');
    body.dataset.cellPixels = cellPixels.join(';');
    body.dataset.sheet = `${SW}x${SH}`;
    body.dataset.pixels = pixelStats(ctx.getImageData(0, 0, C * W, R * H).data, C * W, R * H, colors);
    body.dataset.status = 'ready';
    return;
  }

  // The player.
  const W = Math.max(320, Math.min(1280, window.innerWidth - 16));
  const H = Math.round(W * 9 / 16);
  renderer.setSize(W, H, false);
  let mode = modeOf(hash);
  // The user's orbit (drag to turn, wheel to zoom) turns a proxy camera around the origin: its direction
  // and distance are applied to every viewport's own framing.
  const proxy = new THREE.PerspectiveCamera();
  proxy.position.copy(DEFAULT_DIR).multiplyScalar(ORBIT_BASE);
  const controls = new OrbitControls(proxy, canvas);
  controls.enablePan = false;
  controls.minDistance = ORBIT_BASE * 0.15;
  controls.maxDistance = ORBIT_BASE * 6;
  controls.target.set(0, 0, 0);
  controls.update();

  const legend = document.getElementById('legend');
  motions.forEach((m) => {
    const s = document.createElement('span');
    s.className = 'swatch';
    s.style.background = m.color;
    const statics = m.staticJoints.map((j) => j.name).join(', ');
    legend.append(s, `${m.name}${m.raw ? ' (raw output, before the foot fix)' : ''} (${m.jointCount} joints, ${m.frames} frames` +
      (statics ? `; ${statics} above the moving root ${m.root.name} is static: not drawn, not framed` : '') + ')  ');
  });
  const cameraSel = document.getElementById('camera');
  const options = [['auto', `auto (${modeName(modeOf({ ...hash, layout: 'auto', follow: null, closeup: null }))})`],
    ['row', 'all in one view'], ['split', 'each in its own view']];
  for (const m of motions) options.push([`follow=${m.name}`, `follow ${m.name}`], [`closeup=${m.name}`, `close-up ${m.name}`]);
  for (const [value, text] of options) {
    const o = document.createElement('option');
    o.value = value;
    o.textContent = text;
    cameraSel.append(o);
  }
  cameraSel.value = mode.kind === 'follow' || mode.kind === 'closeup' ? `${mode.kind}=${motions[mode.focus].name}` : hash.layout;
  const rawBox = document.getElementById('raw');
  if (hasRaw) {
    document.getElementById('rawlabel').hidden = false;
    rawBox.checked = hash.raw;
  }
  const scrub = document.getElementById('scrub'), frameLabel = document.getElementById('frame');
  const play = document.getElementById('play'), speed = document.getElementById('speed');
  const loop = document.getElementById('loop');
  scrub.max = String(frames - 1);
  const tl = document.getElementById('timeline');
  let tlCtx = null;
  if (blend) {
    tl.width = W;
    tl.height = 40 + (contacts ? contacts.joints.length * 10 + 4 : 0);
    tl.hidden = false;
    tlCtx = tl.getContext('2d');
    const info = document.getElementById('blendinfo');
    info.hidden = false;
    info.textContent = `map ${blend.map_text ?? '(per-frame weights)'} · switch points ${
      blend.switches.map((s) => s.at).join(', ') || 'none'} · ` +
      blend.names.map((n, k) => `${k}: ${n}`).join(', ') + (contacts ? ` · contacts: ${contacts.joints.join(', ')}` : '');
    tl.addEventListener('click', (e) => { seek(Math.floor((e.offsetX / tl.width) * blend.frames)); });
  }
  const qc = document.getElementById('quality');
  let qCtx = null;
  if (shownQuality.length) {
    qc.width = W;
    qc.height = qualityHeight(shownQuality.length);
    qc.hidden = false;
    qCtx = qc.getContext('2d');
    const q = data.quality;
    const note = document.getElementById('qualityinfo');
    note.hidden = false;
    note.textContent = q.jerk_p99 !== null
      ? `red: jerk above the sources' 99th percentile (${(q.jerk_p99 * 1000).toPrecision(3)} mm/frame³ over ${q.sources.join(', ')})`
      : 'no jerk marks: give the source clips after the output (view OUT.bvh A.bvh B.bvh) for their 99th percentile';
    note.textContent += ` · white: a contact foot slides (over ${(q.slide_speed ?? 0).toFixed(2)} m/s)`;
    qc.addEventListener('click', (e) => { seek(Math.floor((e.offsetX / qc.width) * frames)); });
  }

  let current = hash.frame !== null ? Math.min(hash.frame, frames - 1) : 0;
  let playing = hash.frame === null;
  let clock = 0;
  const render = () => {
    const f = Math.floor(current);
    poseAll(f);
    const dir = proxy.position.clone().normalize();
    renderViews(viewports(mode, W, H), H, dir, proxy.position.length() / ORBIT_BASE);
    scrub.value = String(f);
    frameLabel.textContent = `frame ${f} / ${frames - 1}`;
    if (tlCtx) drawTimeline(tlCtx, 0, 0, tl.width, blend, contacts, colorOf, f, []);
    if (qCtx) drawQuality(qCtx, 0, 0, qc.width, shownQuality, frames, frameTime, data.quality, f);
    return f;
  };
  const seek = (f) => { current = Math.max(0, Math.min(frames - 1, f)); render(); };
  scrub.addEventListener('input', () => { playing = false; play.textContent = 'play'; seek(+scrub.value); });
  play.addEventListener('click', () => { playing = !playing; play.textContent = playing ? 'pause' : 'play'; clock = 0; });
  play.textContent = playing ? 'pause' : 'play';
  controls.addEventListener('change', () => { if (!playing) render(); });
  // The camera choice and the raw output go into the hash (a link keeps them); the raw motion needs a
  // rebuilt scene, so that one reloads.
  const setHash = (key, value) => {
    const drop = key === 'camera' ? ['layout', 'follow', 'closeup', 'frame'] : [key, 'frame'];
    const parts = location.hash.replace(/^#/, '').split('&').filter((p) => p && !drop.includes(p.split('=')[0]));
    if (key !== 'camera') parts.push(`${key}=${value}`);
    else if (value !== 'auto') parts.push(value.includes('=') ? value : `layout=${value}`);
    parts.push(`frame=${Math.floor(current)}`);
    location.hash = parts.join('&');
  };
  cameraSel.addEventListener('change', () => setHash('camera', cameraSel.value));
  rawBox.addEventListener('change', () => { setHash('raw', rawBox.checked ? '1' : '0'); location.reload(); });
  window.addEventListener('hashchange', () => {
    const h = parseHash();
    mode = modeOf(h);
    body.dataset.layout = modeName(mode);
    if (h.frame !== null) { playing = false; play.textContent = 'play'; seek(h.frame); } else render();
  });

  const f0 = render();
  // The statistics read the canvas as any page could (drawImage; preserveDrawingBuffer keeps it).
  const copy = document.createElement('canvas');
  copy.width = W;
  copy.height = H;
  const cctx = copy.getContext('2d');
  cctx.drawImage(renderer.domElement, 0, 0);
  body.dataset.frame = String(f0);
  body.dataset.layout = modeName(mode);
  body.dataset.pixels = pixelStats(cctx.getImageData(0, 0, W, H).data, W, H, colors);
  body.dataset.status = 'ready';

  const tick = (now) => {
    if (playing) {
      if (clock) current += ((now - clock) / 1000 / frameTime) * +speed.value;
      clock = now;
      if (current > frames - 1) {
        if (loop.checked) current %= frames;
        else { current = frames - 1; playing = false; play.textContent = 'play'; }
      }
      render();
    } else clock = 0;
    requestAnimationFrame(tick);
  };
  requestAnimationFrame(tick);
}

try {
  main();
} catch (e) {
  fail(e && e.message ? e.message : String(e));
}
