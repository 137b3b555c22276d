// The path-detail viewer: the exported scene (scene.json, scene.bin, model.glb) drawn with the three.js
// material, in a float render target, then encoded for display as `path-detail render` writes a PNG.
//
// State lives in the URL hash, with render's conventions (render/camera.py, cli/render_cmd.py):
//   #view=AZ,EL,DIST&light=AZ,EL&aa=1&shadows=1&curved=1&size=WxH&aov=height|normal|feature&split=F&pan=X,Y
// view: degrees around the model's centre and the distance in bounding radii; light: degrees; size: the
// canvas in pixels; split: relief mapping right of the fraction F of the width; pan: the target moved by
// X, Y bounding radii along the image's right and up (render has no pan: a panned view is the page's own).
import * as THREE from 'three';
import { PathDetail, PathDetailMaterial, ReliefMaterial, direction, loadGLB } from './path-detail-material.js';

const $ = (id) => document.getElementById(id);
const AOVS = {color: 0, height: 1, normal: 2, feature: 3};

// --- camera: render/camera.py ---------------------------------------------------------------------------

function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function unit(a) { const n = Math.hypot(a[0], a[1], a[2]); return [a[0] / n, a[1] / n, a[2] / n]; }

/** World → view rows (s, u, -f) and the eye, as camera.look_at. */
function lookAt(eye, target) {
  const f = unit(sub(target, eye));
  let up = [0, 1, 0];
  if (Math.abs(f[1]) > 0.9999) up = [0, 0, f[1] < 0 ? -1 : 1];
  const s = unit(cross(f, up));
  const u = cross(s, f);
  const m = new THREE.Matrix4();
  const dot = (r) => -(r[0] * eye[0] + r[1] * eye[1] + r[2] * eye[2]);
  m.set(s[0], s[1], s[2], dot(s), u[0], u[1], u[2], dot(u), -f[0], -f[1], -f[2], dot(f.map((x) => -x)), 0, 0, 0, 1);
  return {view: m, s, u};
}

function perspective(fov, aspect, near, far) {
  const f = 1 / Math.tan(fov * Math.PI / 360);
  const m = new THREE.Matrix4();
  m.set(f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), 2 * far * near / (near - far), 0, 0, -1, 0);
  return m;
}

/** A three.js camera at `render --view AZ,EL,DIST --fov FOV` (orbit_camera), panned by pan radii. */
function orbitCamera(cam, state, width, height) {
  const {centre, radius, fov} = cam;
  const [az, el, dist] = state.view;
  const distance = dist * radius;
  const d = direction(az, el);
  let target = centre.slice();
  if (state.pan[0] || state.pan[1]) {
    const basis = lookAt(centre.map((c, i) => c + distance * d[i]), centre);
    target = centre.map((c, i) => c + radius * (state.pan[0] * basis.s[i] + state.pan[1] * basis.u[i]));
  }
  const eye = target.map((c, i) => c + distance * d[i]);
  const near = Math.max(distance - 1.5 * radius, distance * 1e-3, 1e-4);
  const far = distance + 1.5 * radius;
  const camera = new THREE.Camera();
  camera.matrixAutoUpdate = false;
  camera.matrix.copy(lookAt(eye, target).view).invert();
  camera.matrixWorldNeedsUpdate = true;
  camera.projectionMatrix.copy(perspective(fov, width / height, near, far));
  camera.projectionMatrixInverse.copy(camera.projectionMatrix).invert();
  return camera;
}

// --- the URL hash ---------------------------------------------------------------------------------------

function numbers(text, counts, name) {
  const v = text.split(',').map(Number);
  if (!counts.includes(v.length) || v.some((x) => !Number.isFinite(x))) throw new Error(`${name}=${text}: expected ${counts.join(' or ')} numbers`);
  return v;
}

function parseHash(hash, defaults) {
  const state = structuredClone(defaults);
  const params = new URLSearchParams(hash.replace(/^#/, ''));
  for (const [key, value] of params) {
    if (key === 'view') {
      const v = numbers(value, [2, 3], 'view');
      if (v.length === 2) v.push(defaults.view[2]);
      if (v[1] < -90 || v[1] > 90 || v[2] <= 0) throw new Error(`view=${value}: elevation in [-90, 90], distance > 0`);
      state.view = v;
    } else if (key === 'light') {
      const v = numbers(value, [2], 'light');
      if (v[1] < -90 || v[1] > 90) throw new Error(`light=${value}: elevation in [-90, 90]`);
      state.light = v;
    } else if (['aa', 'shadows', 'curved'].includes(key)) {
      if (!['0', '1'].includes(value)) throw new Error(`${key}=${value}: 0 or 1`);
      state[key] = value === '1';
    } else if (key === 'size') {
      const m = /^(\d+)(?:x(\d+))?$/i.exec(value);
      const w = m && +m[1], h = m && +(m[2] || m[1]);
      if (!m || w < 1 || h < 1 || w > 4096 || h > 4096) throw new Error(`size=${value}: WxH, 1 to 4096`);
      state.size = [w, h];
    } else if (key === 'aov') {
      if (!(value in AOVS)) throw new Error(`aov=${value}: one of ${Object.keys(AOVS).join(', ')}`);
      state.aov = value;
    } else if (key === 'split') {
      const f = Number(value);
      if (!(f >= 0 && f <= 1)) throw new Error(`split=${value}: a fraction in [0, 1]`);
      state.split = f;
    } else if (key === 'pan') {
      state.pan = numbers(value, [2], 'pan');
    } else {
      throw new Error(`unknown hash parameter ${key}`);
    }
  }
  return state;
}

function formatHash(state) {
  const g = (x) => String(+x.toFixed(4));
  const parts = [`view=${state.view.map(g).join(',')}`, `light=${state.light.map(g).join(',')}`,
    `aa=${+state.aa}`, `shadows=${+state.shadows}`, `curved=${+state.curved}`, `size=${state.size.join('x')}`];
  if (state.aov !== 'color') parts.push(`aov=${state.aov}`);
  if (state.split !== null) parts.push(`split=${g(state.split)}`);
  if (state.pan[0] || state.pan[1]) parts.push(`pan=${state.pan.map(g).join(',')}`);
  return '#' + parts.join('&');
}

// --- display: linear float target → the canvas --------------------------------------------------------

const DISPLAY_VERTEX = `
in vec3 position;
void main() { gl_Position = vec4(position.xy, 0.0, 1.0); }`;

// colour as image.write_image encodes a PNG (IEC 61966-2-1, clipped), the empty pixels the background;
// AOVs: height grey from h_min (black) to h_top (white), normals 0.5 + 0.5 n, feature ids hashed
const DISPLAY_FRAGMENT = `
precision highp float;
precision highp int;
uniform highp sampler2D u_color;
uniform highp sampler2D u_hit;
uniform highp sampler2D u_normal;
uniform int u_mode;
uniform vec3 u_background;
uniform vec2 u_hrange;
out vec4 o_color;
vec3 srgb(vec3 x) {
  x = clamp(x, 0.0, 1.0);
  return mix(1.055 * pow(x, vec3(1.0 / 2.4)) - 0.055, 12.92 * x, vec3(lessThanEqual(x, vec3(0.0031308))));
}
vec3 hashed(float id) {
  float h = fract(sin(id * 12.9898 + 1.0) * 43758.5453);
  return 0.35 + 0.6 * abs(fract(h + vec3(0.0, 0.33, 0.67)) * 2.0 - 1.0);
}
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 c = texelFetch(u_color, p, 0);
  if (u_mode == 0) {
    o_color = vec4(srgb(c.a <= 0.0 ? u_background : c.rgb), 1.0);
    return;
  }
  vec4 hit = texelFetch(u_hit, p, 0);
  if (hit.w <= 0.0) { o_color = vec4(srgb(u_background), 1.0); return; }
  if (u_mode == 1) {
    float t = (hit.x - u_hrange.x) / max(u_hrange.y - u_hrange.x, 1e-9);
    o_color = vec4(vec3(clamp(t, 0.0, 1.0)), 1.0);
  } else if (u_mode == 2) {
    o_color = vec4(0.5 + 0.5 * texelFetch(u_normal, p, 0).xyz, 1.0);
  } else {
    o_color = vec4(hit.z < 0.0 ? vec3(0.25) : hashed(hit.z), 1.0);
  }
}`;

// --- the viewer -----------------------------------------------------------------------------------------

class Viewer {
  constructor(detail, geometry) {
    this.detail = detail;
    const m = detail.manifest;
    this.canvas = $('canvas');
    this.renderer = new THREE.WebGLRenderer({canvas: this.canvas, antialias: false, alpha: false, preserveDrawingBuffer: true});
    this.renderer.setPixelRatio(1);
    this.renderer.autoClear = false;
    this.gl = this.renderer.getContext();
    const info = this.gl.getExtension('WEBGL_debug_renderer_info');
    this.rendererName = info ? this.gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : this.gl.getParameter(this.gl.RENDERER);
    this.defaults = {view: m.camera.view.slice(), light: m.camera.light.slice(), aa: false, shadows: true,
      curved: m.curved_default, size: [512, 512], aov: 'color', split: null, pan: [0, 0]};
    this.material = new PathDetailMaterial(detail, {curved: m.curved_default});
    this.scene = new THREE.Scene();
    const mesh = new THREE.Mesh(geometry, this.material);
    mesh.frustumCulled = false;
    this.scene.add(mesh);
    if (m.relief) {
      this.relief = new ReliefMaterial(detail);
      this.reliefScene = new THREE.Scene();
      const rmesh = new THREE.Mesh(geometry, this.relief);
      rmesh.frustumCulled = false;
      this.reliefScene.add(rmesh);
    }
    const tri = new THREE.BufferGeometry();
    tri.setAttribute('position', new THREE.BufferAttribute(new Float32Array([-1, -1, 0, 3, -1, 0, -1, 3, 0]), 3));
    this.display = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3, vertexShader: DISPLAY_VERTEX, fragmentShader: DISPLAY_FRAGMENT,
      depthTest: false, depthWrite: false, blending: THREE.NoBlending,
      uniforms: {u_color: {value: null}, u_hit: {value: null}, u_normal: {value: null}, u_mode: {value: 0},
        u_background: {value: m.shading.background.slice()},
        u_hrange: {value: m.detail ? [m.detail.h_min, m.detail.h_top] : [0, 0]}},
    });
    const quad = new THREE.Mesh(tri, this.display);
    quad.frustumCulled = false;
    this.displayScene = new THREE.Scene();
    this.displayScene.add(quad);
    this.frames = 0;
    this.times = [];
    this.firstFrameMs = null;
    this.pending = false;
    this.state = this.defaults;
    this.bindControls();
  }

  setState(state, {writeHash = true} = {}) {
    this.state = state;
    if (writeHash) history.replaceState(null, '', formatHash(state));
    const s = state;
    $('light-az').value = s.light[0]; $('light-el').value = s.light[1];
    $('aa').checked = s.aa; $('shadows').checked = s.shadows; $('curved').checked = s.curved;
    $('aov').value = s.aov;
    $('split').checked = s.split !== null; $('split').disabled = !this.relief;
    $('split-at').value = s.split ?? 0.5; $('split-at').disabled = s.split === null;
    this.material.setOptions({aa: s.aa, shadows: s.shadows, curved: s.curved, aov: s.aov !== 'color'});
    this.material.setLight(...s.light);
    if (this.relief) { this.relief.setOptions({shadows: s.shadows}); this.relief.setLight(...s.light); }
    // the variant the next frame compiles (pathDetail.defines: the one the last frame drew)
    if (window.pathDetail) window.pathDetail.requested = {...this.material.defines};
    this.request();
  }

  update(change) { this.setState({...this.state, ...change}); }

  request() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => { this.pending = false; this.frame(); });
  }

  target(w, h, count) {
    const t = this.rt;
    if (t && t.width === w && t.height === h && t.textures.length === count) return t;
    if (t) t.dispose();
    this.rt = new THREE.WebGLRenderTarget(w, h, {count, type: THREE.FloatType, format: THREE.RGBAFormat,
      minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, depthBuffer: true, generateMipmaps: false});
    return this.rt;
  }

  /** Draw one frame and wait for it (a one-pixel read); returns its milliseconds. */
  draw() {
    const s = this.state, [w, h] = s.size;
    if (this.canvas.width !== w || this.canvas.height !== h) this.renderer.setSize(w, h, true);
    const aov = s.aov !== 'color';
    const rt = this.target(w, h, aov ? 4 : 1);
    const camera = orbitCamera(this.detail.manifest.camera, s, w, h);
    const t0 = performance.now();
    rt.scissorTest = false;
    this.renderer.setRenderTarget(rt);
    this.renderer.setClearColor(0x000000, 0);
    this.renderer.clear(true, true, false);
    const split = s.split !== null && this.relief ? Math.round(s.split * w) : null;
    if (split === null) {
      this.renderer.render(this.scene, camera);
    } else {
      rt.scissorTest = true;
      rt.scissor.set(0, 0, split, h);
      this.renderer.setRenderTarget(rt);
      if (split > 0) this.renderer.render(this.scene, camera);
      rt.scissor.set(split, 0, w - split, h);
      this.renderer.setRenderTarget(rt);
      if (split < w) this.renderer.render(this.reliefScene, camera);
      rt.scissorTest = false;
    }
    const u = this.display.uniforms;
    u.u_color.value = rt.textures[0];
    u.u_hit.value = aov ? rt.textures[1] : rt.textures[0];
    u.u_normal.value = aov ? rt.textures[2] : rt.textures[0];
    u.u_mode.value = AOVS[s.aov];
    this.renderer.setRenderTarget(null);
    this.renderer.render(this.displayScene, camera);
    this.gl.readPixels(0, 0, 1, 1, this.gl.RGBA, this.gl.UNSIGNED_BYTE, new Uint8Array(4));
    const ms = performance.now() - t0;
    const bar = $('splitbar');
    bar.style.display = split === null ? 'none' : 'block';
    if (split !== null) bar.style.left = `${split}px`;
    return ms;
  }

  frame() {
    try {
      const ms = this.draw();
      this.frames += 1;
      if (this.firstFrameMs === null) this.firstFrameMs = ms;  // includes the compile
      else { this.times.push(ms); if (this.times.length > 15) this.times.shift(); }
      this.publish();
      if (this.frames < 3) this.request();  // two more frames time the variant without its compile
    } catch (err) {
      fail(err);
    }
  }

  msPerFrame() {
    const t = this.times.length ? [...this.times].sort((a, b) => a - b) : [this.firstFrameMs];
    return t[Math.floor(t.length / 2)];
  }

  publish() {
    const ms = this.msPerFrame();
    const defines = {...this.material.defines};
    $('stats').textContent = `${this.rendererName}\n${this.state.size.join('×')} · ${ms.toFixed(1)} ms/frame · ` +
      `${(1000 / ms).toFixed(1)} fps (median of the last ${this.times.length || 1})\nvariant: ` +
      Object.entries(defines).map(([k, v]) => `${k}=${v}`).join(' ') +
      (this.relief && this.state.split !== null ? `\nright of the line: relief mapping ${this.detail.manifest.relief.resolution}²` : '');
    const pd = window.pathDetail || {};
    Object.assign(pd, {ready: true, frames: this.frames, msPerFrame: ms,
      firstFrameMs: this.firstFrameMs, renderer: this.rendererName, defines, state: structuredClone(this.state),
      hash: formatHash(this.state)});
    window.pathDetail = pd;
  }

  bindControls() {
    const c = this.canvas;
    let drag = null;
    c.addEventListener('contextmenu', (e) => e.preventDefault());
    c.addEventListener('pointerdown', (e) => { drag = {x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2}; c.setPointerCapture(e.pointerId); });
    c.addEventListener('pointerup', () => { drag = null; });
    c.addEventListener('pointermove', (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      const s = this.state;
      if (drag.pan) {
        const k = 2 * s.view[2] * Math.tan(this.detail.manifest.camera.fov * Math.PI / 360) / s.size[1];
        this.update({pan: [s.pan[0] - dx * k, s.pan[1] + dy * k]});
      } else {
        this.update({view: [s.view[0] - dx * 0.4, Math.max(-90, Math.min(90, s.view[1] + dy * 0.4)), s.view[2]]});
      }
    });
    c.addEventListener('wheel', (e) => {
      e.preventDefault();
      const s = this.state;
      this.update({view: [s.view[0], s.view[1], Math.max(1.05, s.view[2] * Math.exp(e.deltaY * 0.001))]});
    }, {passive: false});
    c.addEventListener('dblclick', () => this.setState({...this.defaults, size: this.state.size}));
    $('light-az').addEventListener('input', (e) => this.update({light: [+e.target.value, this.state.light[1]]}));
    $('light-el').addEventListener('input', (e) => this.update({light: [this.state.light[0], +e.target.value]}));
    for (const key of ['aa', 'shadows', 'curved']) $(key).addEventListener('change', (e) => this.update({[key]: e.target.checked}));
    $('aov').addEventListener('change', (e) => this.update({aov: e.target.value}));
    $('split').addEventListener('change', (e) => this.update({split: e.target.checked ? +$('split-at').value : null}));
    $('split-at').addEventListener('input', (e) => this.update({split: +e.target.value}));
    window.addEventListener('hashchange', () => this.fromHash());
  }

  fromHash() {
    try {
      this.setState(parseHash(location.hash, this.defaults), {writeHash: false});
      $('message').textContent = '';
    } catch (err) {
      $('message').textContent = `URL: ${err.message}`;
      this.setState(this.state, {writeHash: false});
    }
  }

  /** Time `n` frames of the current state (each waited for); the median in milliseconds. */
  bench(n = 10) {
    const t = [];
    for (let i = 0; i < n; i++) t.push(this.draw());
    t.sort((a, b) => a - b);
    return t[Math.floor(t.length / 2)];
  }
}

function fail(err) {
  $('message').textContent = String(err && err.message || err);
  window.pathDetail = {...(window.pathDetail || {}), ready: false, error: String(err && err.message || err)};
  console.error(err);
}

async function main() {
  const detail = await PathDetail.load('scene.json');
  const geometry = await loadGLB(new URL(detail.manifest.mesh, detail.base));
  $('title').textContent = detail.manifest.title;
  const viewer = new Viewer(detail, geometry);
  window.pathDetail = {ready: false, frames: 0, bench: (n) => viewer.bench(n),
    pixels: () => viewer.canvas.toDataURL('image/png'),
    setHash: (hash) => { location.hash = hash; }};
  viewer.fromHash();
}

main().catch(fail);
