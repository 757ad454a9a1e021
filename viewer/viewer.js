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
    const info = checkBvh(entry.file, entry.bvh);
    const { skeleton, clip } = loadWithThree(entry.file, entry.bvh);
    this.bones = skeleton.bones;
    this.joints = this.bones.filter((b) => b.name !== 'ENDSITE');
    if (this.joints.length !== info.joints)
      throw new Error(`${entry.file}: three.js read ${this.joints.length} joints, the file has ${info.joints}`);
    this.jointCount = info.joints;
    this.frames = info.frames;
    this.frameTime = info.frameTime;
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
    this.jointMat = new THREE.MeshBasicMaterial({ color });
    this.boneMat = new THREE.MeshLambertMaterial({ color });
    this.jointMeshes = [];
    this.boneMeshes = [];
    this.contactMeshes = [];
  }

  pose(frame) {
    const f = Math.max(0, Math.min(this.frames - 1, frame));
    for (const t of this.tracks) {
      if (t.prop === 'quaternion') t.bone.quaternion.fromArray(t.values, 4 * f);
      else t.bone.position.fromArray(t.values, 3 * f).sub(t.offset);
    }
    this.group.updateMatrixWorld(true);
  }

  // World-space joint positions of the current pose, relative to the group (for bounds).
  localPoints() {
    const inv = new THREE.Matrix4().copy(this.group.matrixWorld).invert();
    return this.bones.map((b) => new THREE.Vector3().setFromMatrixPosition(b.matrixWorld).applyMatrix4(inv));
  }

  build(scene, jointRadius, boneRadius) {
    const sphere = new THREE.SphereGeometry(1, 16, 12);
    const cylinder = new THREE.CylinderGeometry(1, 1, 1, 10);
    for (const j of this.joints) {
      const m = new THREE.Mesh(sphere, this.jointMat);
      m.scale.setScalar(jointRadius);
      this.jointMeshes.push({ bone: j, mesh: m });
      scene.add(m);
    }
    for (const b of this.bones) {
      if (!b.parent || !b.parent.isBone) continue;
      const m = new THREE.Mesh(cylinder, this.boneMat);
      this.boneMeshes.push({ bone: b, mesh: m, radius: boneRadius });
      scene.add(m);
    }
  }

  addContacts(scene, contacts, radius) {
    const mat = new THREE.MeshBasicMaterial({ color: CONTACT_COLOR });
    const sphere = new THREE.SphereGeometry(1, 16, 12);
    contacts.joints.forEach((name, c) => {
      const bone = this.joints.find((j) => j.name === name || j.name.endsWith(':' + name));
      if (!bone) return;
      const m = new THREE.Mesh(sphere, mat);
      m.scale.setScalar(radius);
      this.contactMeshes.push({ bone, mesh: m, values: contacts.values[c] });
      scene.add(m);
    });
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

// ---- the page ---------------------------------------------------------------------------------------

function parseHash() {
  const h = {};
  for (const part of location.hash.replace(/^#/, '').split('&')) {
    const [k, v] = part.split('=');
    if (k) h[k] = v ?? '';
  }
  const pair = (s, a, b) => {
    const m = /^(\d+)x(\d+)$/.exec(s ?? '');
    return m ? [Math.max(1, +m[1]), Math.max(1, +m[2])] : [a, b];
  };
  return {
    frame: h.frame !== undefined && /^\d+$/.test(h.frame) ? +h.frame : null,
    sheet: h.sheet !== undefined ? pair(h.sheet, 4, 2) : null,
    cell: pair(h.cell, 320, 240),
  };
}

function main() {
  const data = JSON.parse(document.getElementById('skelblend-data').textContent);
  const hash = parseHash();
  const motions = data.motions.map((m, i) => new MotionView(i, m, PALETTE[i % PALETTE.length]));
  body.dataset.motions = motions.map((m) => `${m.name}:${m.jointCount}:${m.frames}`).join(';');
  const blend = data.blend, contacts = data.contacts;
  // Timeline colour of trained motion k: the page motion of that name when one is shown, else the next
  // palette colours after the page's own.
  const colorOf = (k) => {
    const shown = motions.findIndex((m) => blend && m.name === blend.names[k]);
    return shown >= 0 ? motions[shown].color : PALETTE[(motions.length + k) % PALETTE.length];
  };

  // Over sampled frames, per motion in its own space: the pose's extent around the root (for the sizes
  // and the spacing) and the whole travel (for the grid).
  const poses = [], travels = [];
  motions.forEach((m) => {
    const pose = new THREE.Box3(), travel = new THREE.Box3();
    const step = Math.max(1, Math.floor(m.frames / 24));
    for (let f = 0; f < m.frames; f += step) {
      m.pose(f);
      const pts = m.localPoints();
      for (const p of pts) {
        travel.expandByPoint(p);
        pose.expandByPoint(new THREE.Vector3(p.x - pts[0].x, p.y, p.z - pts[0].z));
      }
    }
    m.pose(0);
    m.start = m.localPoints()[0];
    poses.push(pose);
    travels.push(travel);
  });
  // Files come in centimetres, metres or inches: each motion is scaled to unit height (its highest
  // joint over the sampled frames above its lowest), so they stand side by side at one size.
  const size = new THREE.Vector3();
  let width = 0;
  const height = 1;
  motions.forEach((m, i) => {
    poses[i].getSize(size);
    const s = size.y > 1e-9 ? 1 / size.y : 1;
    m.scale = s;
    m.group.scale.setScalar(s);
    for (const b of [poses[i], travels[i]]) {
      b.min.multiplyScalar(s);
      b.max.multiplyScalar(s);
    }
    m.start.multiplyScalar(s);
    poses[i].getSize(size);
    width = Math.max(width, size.x, size.z);
  });
  // A clip whose pose box is wide (arms out, a lying pose) gets room, but never more than two heights.
  width = Math.min(width, 2 * height);
  const spacing = Math.max(width * 1.3, height * 0.8);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(BACKGROUND);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.5));
  const union = new THREE.Box3();
  let floor = Infinity;
  motions.forEach((m, i) => {
    m.group.position.set((i - (motions.length - 1) / 2) * spacing - m.start.x, 0, -m.start.z);
    scene.add(m.group);
    m.build(scene, height * 0.022, height * 0.011);
    union.union(travels[i].clone().translate(m.group.position));
    floor = Math.min(floor, poses[i].min.y);
  });
  if (contacts && motions.length) motions[0].addContacts(scene, contacts, height * 0.04);
  if (blend) body.dataset.blend = `${blend.frames}:${blend.motions}:${blend.switches.map((s) => s.at).join(',')}`;
  if (contacts) body.dataset.contacts = motions[0].contactMeshes.map((c) => c.bone.name).join(',');
  const center = union.getCenter(new THREE.Vector3());
  union.getSize(size);
  const extent = Math.ceil(Math.max(size.x, size.z) + 4);
  const grid = new THREE.GridHelper(extent, extent * 2, 0x5a606b, 0x3a3f48);
  grid.position.set(center.x, floor, center.z);
  scene.add(grid);

  const canvas = document.getElementById('view');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  const camera = new THREE.PerspectiveCamera(40, 16 / 9, 0.01, extent * 10);
  // The camera follows the motions' mean root position (they travel), framing the row of skeletons.
  const rowWidth = (motions.length - 1) * spacing + width;
  const target = new THREE.Vector3();
  const follow = () => {
    target.set(0, 0, 0);
    const p = new THREE.Vector3();
    for (const m of motions) target.add(p.setFromMatrixPosition(m.bones[0].matrixWorld));
    target.divideScalar(motions.length);
    target.y = floor + 0.5 * height;
    return target;
  };
  const frameCamera = (aspect) => {
    camera.aspect = aspect;
    camera.updateProjectionMatrix();
    const tanV = Math.tan((20 * Math.PI) / 180);
    const distance = Math.max(rowWidth / 2 / (tanV * aspect), height / 2 / tanV) * 1.25 + width / 2;
    camera.userData.offset = new THREE.Vector3(distance * 0.3, distance * 0.18, distance);
  };
  const frames = Math.max(...motions.map((m) => m.frames));
  const frameTime = motions[0].frameTime;
  let controls = null, posing = false;
  const poseAll = (f) => {
    motions.forEach((m) => { m.pose(f); m.place(f); });
    const t = follow();
    if (controls) {
      // Keep the user's orbit: move camera and target together.
      camera.position.add(t.clone().sub(controls.target));
      controls.target.copy(t);
      posing = true;  // the update's change event must not render again
      controls.update();
      posing = false;
    } else {
      camera.position.copy(t).add(camera.userData.offset);
      camera.lookAt(t);
    }
  };
  const colors = motions.map((m) => m.color);

  if (hash.sheet) {
    // Contact sheet: C x R frames at fixed intervals, each cell labelled, the timeline underneath.
    document.getElementById('app').hidden = true;
    const [C, R] = hash.sheet, [W, H] = hash.cell;
    renderer.setSize(W, H, false);
    frameCamera(W / H);
    const n = C * R;
    const picks = Array.from({ length: n }, (_, i) => (n === 1 ? 0 : Math.round((i * (frames - 1)) / (n - 1))));
    const sheet = document.getElementById('sheet');
    const timelineH = blend ? 40 + (contacts ? contacts.joints.length * 10 + 4 : 0) + 8 : 0;
    sheet.width = C * W;
    sheet.height = R * H + timelineH;
    sheet.hidden = false;
    const ctx = sheet.getContext('2d');
    ctx.fillStyle = BACKGROUND;
    ctx.fillRect(0, 0, sheet.width, sheet.height);
    picks.forEach((f, i) => {
      poseAll(f);
      renderer.render(scene, camera);
      const x = (i % C) * W, y = Math.floor(i / C) * H;
      ctx.drawImage(renderer.domElement, x, y);
      ctx.fillStyle = '#e8e8e8';
      ctx.font = '13px sans-serif';
      ctx.fillText(`frame ${f}`, x + 8, y + 18);
      ctx.strokeStyle = '#000000';
      ctx.strokeRect(x + 0.5, y + 0.5, W - 1, H - 1);
    });
    if (blend) drawTimeline(ctx, 0, R * H + 4, sheet.width, blend, contacts, colorOf, null, picks);
    body.dataset.frame = picks.join(',');
    body.dataset.sheet = `${sheet.width}x${sheet.height}`;
    body.dataset.pixels = pixelStats(ctx.getImageData(0, 0, sheet.width, R * H).data, sheet.width, R * H, colors);
    body.dataset.status = 'ready';
    return;
  }

  // The player.
  const W = Math.max(320, Math.min(1280, window.innerWidth - 16));
  const H = Math.round(W * 9 / 16);
  renderer.setSize(W, H, false);
  frameCamera(W / H);
  poseAll(hash.frame ?? 0);
  controls = new OrbitControls(camera, canvas);
  controls.target.copy(target);
  controls.update();

  const legend = document.getElementById('legend');
  motions.forEach((m) => {
    const s = document.createElement('span');
    s.className = 'swatch';
    s.style.background = m.color;
    legend.append(s, `${m.name} (${m.jointCount} joints, ${m.frames} frames)  `);
  });
  const scrub = document.getElementById('scrub'), label = document.getElementById('frame');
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

  let current = hash.frame !== null ? Math.min(hash.frame, frames - 1) : 0;
  let playing = hash.frame === null;
  let clock = 0;
  const render = () => {
    const f = Math.floor(current);
    poseAll(f);
    renderer.render(scene, camera);
    scrub.value = String(f);
    label.textContent = `frame ${f} / ${frames - 1}`;
    if (tlCtx) drawTimeline(tlCtx, 0, 0, tl.width, blend, contacts, colorOf, f, []);
    return f;
  };
  const seek = (f) => { current = Math.max(0, Math.min(frames - 1, f)); render(); };
  scrub.addEventListener('input', () => { playing = false; play.textContent = 'play'; seek(+scrub.value); });
  play.addEventListener('click', () => { playing = !playing; play.textContent = playing ? 'pause' : 'play'; clock = 0; });
  play.textContent = playing ? 'pause' : 'play';
  controls.addEventListener('change', () => { if (!playing && !posing) render(); });
  window.addEventListener('hashchange', () => {
    const h = parseHash();
    if (h.frame !== null) { playing = false; play.textContent = 'play'; seek(h.frame); }
  });

  const f0 = render();
  // The statistics read the canvas as any page could (drawImage; preserveDrawingBuffer keeps it).
  const copy = document.createElement('canvas');
  copy.width = W;
  copy.height = H;
  const cctx = copy.getContext('2d');
  cctx.drawImage(renderer.domElement, 0, 0);
  body.dataset.frame = String(f0);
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
