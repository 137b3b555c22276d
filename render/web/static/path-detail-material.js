// path-detail's three.js material: Bosch & Patow's path-based surface detail as a THREE.RawShaderMaterial.
//
//   import * as THREE from 'three';
//   import { PathDetail, PathDetailMaterial, pathDetailGeometry } from './path-detail-material.js';
//   const detail = await PathDetail.load('scene.json');          // written by `path-detail view --export DIR`
//   const mesh = new THREE.Mesh(pathDetailGeometry(geometry), new PathDetailMaterial(detail, {shadows: true}));
//
// The GLSL is the renderer's own (render/shaders/*.glsl, assembled for GLSL ES 3.00 by render/program.py);
// the defines of every variant come from the manifest (render.detail.variant_defines), never from this file.
// Conventions (render/camera.py, render/mesh.py): +Y up; a direction of azimuth AZ and elevation EL degrees is
// (cos EL sin AZ, sin EL, cos EL cos AZ); the light is directional, towards the light; UVs v up; the mesh
// is drawn at the top of the detail's slab; colours are linear RGB (encode them for display yourself).
import * as THREE from 'three';

export const MANIFEST_FORMAT = 'path-detail/web';
export const MANIFEST_VERSION = 1;

/** Unit vector [x, y, z] of azimuth / elevation in degrees (render/camera.py `direction`). */
export function direction(azimuth, elevation) {
  const a = azimuth * Math.PI / 180, e = elevation * Math.PI / 180;
  return [Math.cos(e) * Math.sin(a), Math.sin(e), Math.cos(e) * Math.cos(a)];
}

function typed(buffer, desc, Type) {
  if (desc.offset % Type.BYTES_PER_ELEMENT || desc.offset + desc.length > buffer.byteLength) {
    throw new Error(`path-detail: texture at ${desc.offset} (+${desc.length}) lies outside the binary`);
  }
  return new Type(buffer, desc.offset, desc.length / Type.BYTES_PER_ELEMENT);
}

function floatTexture(buffer, desc) {
  const [h, w] = desc.shape;
  const tex = new THREE.DataTexture(typed(buffer, desc, Float32Array), w, h, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.needsUpdate = true;
  return tex;
}

function stripVersion(source) {
  // three.js writes the #version line itself (glslVersion: THREE.GLSL3), then its defines
  const nl = source.indexOf('\n');
  if (!/^\s*#\s*version\s+300\s+es/.test(source.slice(0, nl))) throw new Error('path-detail: not a GLSL ES 3.00 source');
  return source.slice(nl + 1);
}

/** The exported detail: the manifest, its textures as three.js textures, the variants' defines. */
export class PathDetail {
  /** Fetch the manifest (scene.json) and its binary. */
  static async load(url = 'scene.json') {
    const base = new URL(url, document.baseURI);
    const response = await fetch(base);
    if (!response.ok) throw new Error(`path-detail: ${base}: HTTP ${response.status}`);
    const manifest = await response.json();
    const bin = await fetch(new URL(manifest.binary, base));
    if (!bin.ok) throw new Error(`path-detail: ${manifest.binary}: HTTP ${bin.status}`);
    return new PathDetail(manifest, await bin.arrayBuffer(), base);
  }

  constructor(manifest, buffer, base = null) {
    if (manifest.format !== MANIFEST_FORMAT || manifest.version !== MANIFEST_VERSION) {
      throw new Error(`path-detail: not a ${MANIFEST_FORMAT} version ${MANIFEST_VERSION} manifest`);
    }
    this.manifest = manifest;
    this.base = base;
    this.textures = {};
    const d = manifest.detail;
    if (d) {
      this.textures.grid = floatTexture(buffer, d.textures.grid);
      this.textures.data = floatTexture(buffer, d.textures.data);
    }
    const r = manifest.relief;
    if (r) {
      const mips = r.levels.map((desc) => ({data: typed(buffer, desc, Uint16Array), width: desc.shape[1], height: desc.shape[0]}));
      const relief = new THREE.DataTexture(mips[0].data, mips[0].width, mips[0].height, THREE.RGBAFormat, THREE.HalfFloatType);
      relief.mipmaps = mips;
      relief.minFilter = THREE.LinearMipmapLinearFilter;
      relief.magFilter = THREE.LinearFilter;
      relief.generateMipmaps = false;
      relief.needsUpdate = true;
      const m = r.material;
      const material = new THREE.DataTexture(typed(buffer, m, Uint8Array), m.shape[1], m.shape[0], THREE.RedFormat, THREE.UnsignedByteType);
      material.minFilter = material.magFilter = THREE.NearestFilter;
      material.unpackAlignment = 1;
      material.generateMipmaps = false;
      material.needsUpdate = true;
      this.textures.relief = relief;
      this.textures.reliefMaterial = material;
    }
  }

  /** The variant `render` compiles for these options: {defines, uniforms}. */
  variant({aa = false, shadows = true, curved = false, aov = false} = {}) {
    const key = (v) => v.aa === +aa && v.shadows === +shadows && v.curved === +curved && v.aov === +aov;
    const found = this.manifest.variants.find(key);
    if (!found) throw new Error('path-detail: no such variant');
    return found;
  }
}

function checkDeclared(defines, declared, name) {
  const unknown = Object.keys(defines).filter((k) => !declared.includes(k));
  if (unknown.length) throw new Error(`path-detail: ${name}: define(s) ${unknown.join(', ')} not declared in the GLSL`);
}

/** Shared by both materials: camera, eye and light from the three.js camera and the object's transform. */
class SurfaceMaterial extends THREE.RawShaderMaterial {
  constructor(detail, shader, uniforms) {
    const s = detail.manifest.shading;
    super({
      glslVersion: THREE.GLSL3,
      vertexShader: stripVersion(shader.vertex),
      fragmentShader: stripVersion(shader.fragment),
      side: THREE.DoubleSide,           // two-sided, as the renderer draws
      blending: THREE.NoBlending,       // the AOV outputs carry alpha 0
      depthFunc: THREE.LessDepth,
      uniforms: {
        u_view_projection: {value: new THREE.Matrix4()},
        u_eye: {value: new THREE.Vector3()},
        u_light_dir: {value: new THREE.Vector3()},
        u_light_color: {value: s.light_color.slice()},
        u_ambient: {value: s.ambient.slice()},
        ...uniforms,
      },
    });
    this.detail = detail;
    this.declared = shader.declared;
    /** World direction towards the light (unit). */
    this.lightDirection = new THREE.Vector3(...direction(...detail.manifest.camera.light));
    this._inverse = new THREE.Matrix4();
  }

  /** Light from azimuth / elevation in degrees (render's --light). */
  setLight(azimuth, elevation) {
    this.lightDirection.set(...direction(azimuth, elevation));
  }

  onBeforeRender(renderer, scene, camera, geometry, object) {
    // the shader works in the mesh's own frame: the view-projection carries the object's transform,
    // the eye and the light are taken into that frame
    const u = this.uniforms;
    u.u_view_projection.value.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).multiply(object.matrixWorld);
    this._inverse.copy(object.matrixWorld).invert();
    u.u_eye.value.setFromMatrixPosition(camera.matrixWorld).applyMatrix4(this._inverse);
    u.u_light_dir.value.copy(this.lightDirection).transformDirection(this._inverse);
    this.uniformsNeedUpdate = true;
  }
}

/** Path-based surface detail (surface.glsl). Options: aa, shadows, curved (mesh curvature along the
 *  ray; default the manifest's), aov (write height / distance / feature id, normals to attachments 1-3). */
export class PathDetailMaterial extends SurfaceMaterial {
  constructor(detail, options = {}) {
    const m = detail.manifest;
    const base = m.shading.base_material;
    const uniforms = {
      u_base_diffuse: {value: base.diffuse.slice()},
      u_base_specular: {value: base.specular.slice()},
      u_base_shininess: {value: base.shininess},
    };
    if (m.detail) {
      uniforms.u_grid = {value: detail.textures.grid};
      uniforms.u_data = {value: detail.textures.data};
      for (const [name, value] of Object.entries(m.detail.uniforms)) uniforms[name] = {value};
    }
    super(detail, m.shaders.surface, uniforms);
    this.setOptions({aa: false, shadows: true, curved: m.curved_default, aov: false, ...options});
  }

  /** Switch the variant (recompiles on the next render). */
  setOptions(options) {
    this.options = {...this.options, ...options};
    const v = this.detail.variant(this.options);
    checkDeclared(v.defines, this.declared, 'surface.glsl');
    this.defines = {...v.defines};
    for (const [name, value] of Object.entries(v.uniforms)) this.uniforms[name] = {value};
    this.needsUpdate = true;
  }
}

/** The relief-mapping baseline (relief.glsl) on the same mesh: the map rasterized from the same paths. */
export class ReliefMaterial extends SurfaceMaterial {
  constructor(detail, options = {}) {
    const r = detail.manifest.relief;
    if (!r) throw new Error('path-detail: the export has no relief map (its detail was an encoded .exr)');
    const uniforms = {u_relief: {value: detail.textures.relief}, u_material: {value: detail.textures.reliefMaterial}};
    for (const [name, value] of Object.entries(r.uniforms)) uniforms[name] = {value};
    super(detail, detail.manifest.shaders.relief, uniforms);
    this.setOptions({shadows: true, ...options});
  }

  setOptions(options) {
    this.options = {...this.options, ...options};
    this.defines = {...this.detail.manifest.relief.defines, RELIEF_SHADOWS: this.options.shadows ? 1 : 0};
    checkDeclared(this.defines, this.declared, 'relief.glsl');
    this.needsUpdate = true;
  }
}

/** The vertex attributes the shaders read (in_position, in_normal, in_uv, in_tangent, in_uv_scale,
 *  in_curvature), added to a geometry that has position, normal and uv: tangents from three.js
 *  (computeTangents; an index is needed), the world length of one texture unit along u and v per
 *  vertex (averaged over its triangles), zero curvature (draw with curved: false). The viewer's
 *  model.glb carries the renderer's own attributes instead (loadGLB). */
export function pathDetailGeometry(geometry) {
  const g = geometry;
  if (g.attributes.in_position) return g;
  if (!g.attributes.tangent) g.computeTangents();
  const pos = g.attributes.position, uv = g.attributes.uv, n = pos.count;
  const scale = new Float32Array(2 * n), weight = new Float32Array(n);
  const index = g.index ? g.index.array : [...Array(n).keys()];
  const p = [new THREE.Vector3(), new THREE.Vector3(), new THREE.Vector3()];
  const e1 = new THREE.Vector3(), e2 = new THREE.Vector3(), dpu = new THREE.Vector3(), dpv = new THREE.Vector3();
  for (let f = 0; f + 2 < index.length; f += 3) {
    const ids = [index[f], index[f + 1], index[f + 2]];
    ids.forEach((i, k) => p[k].fromBufferAttribute(pos, i));
    const du1 = uv.getX(ids[1]) - uv.getX(ids[0]), dv1 = uv.getY(ids[1]) - uv.getY(ids[0]);
    const du2 = uv.getX(ids[2]) - uv.getX(ids[0]), dv2 = uv.getY(ids[2]) - uv.getY(ids[0]);
    const det = du1 * dv2 - du2 * dv1;
    if (Math.abs(det) < 1e-20) continue;
    e1.subVectors(p[1], p[0]); e2.subVectors(p[2], p[0]);
    dpu.copy(e1).multiplyScalar(dv2).addScaledVector(e2, -dv1).divideScalar(det);
    dpv.copy(e2).multiplyScalar(du1).addScaledVector(e1, -du2).divideScalar(det);
    for (const i of ids) { scale[2 * i] += dpu.length(); scale[2 * i + 1] += dpv.length(); weight[i] += 1; }
  }
  for (let i = 0; i < n; i++) { const w = weight[i] || 1; scale[2 * i] /= w; scale[2 * i + 1] /= w; }
  g.setAttribute('in_position', pos);
  g.setAttribute('in_normal', g.attributes.normal);
  g.setAttribute('in_uv', uv);
  g.setAttribute('in_tangent', g.attributes.tangent);
  g.setAttribute('in_uv_scale', new THREE.BufferAttribute(scale, 2));
  g.setAttribute('in_curvature', new THREE.BufferAttribute(new Float32Array(2 * n), 2));
  return g;
}

const COMPONENTS = {SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4};
const TYPES = {5121: Uint8Array, 5123: Uint16Array, 5125: Uint32Array, 5126: Float32Array};

/** A BufferGeometry from path-detail's model.glb (one mesh, one primitive; its _UV, _TANGENT, _UV_SCALE,
 *  _CURVATURE attributes are the renderer's vertex layout, render/mesh.py). */
export async function loadGLB(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`path-detail: ${url}: HTTP ${response.status}`);
  const buffer = await response.arrayBuffer();
  const head = new DataView(buffer);
  if (head.getUint32(0, true) !== 0x46546c67) throw new Error(`path-detail: ${url}: not glTF binary`);
  const jsonLength = head.getUint32(12, true);
  const json = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 20, jsonLength)));
  const binStart = 20 + jsonLength + 8;
  const accessor = (i) => {
    const a = json.accessors[i], view = json.bufferViews[a.bufferView];
    const Type = TYPES[a.componentType], size = COMPONENTS[a.type];
    const array = new Type(buffer, binStart + (view.byteOffset || 0) + (a.byteOffset || 0), a.count * size);
    return new THREE.BufferAttribute(array, size);
  };
  const prim = json.meshes[0].primitives[0], attr = prim.attributes;
  const g = new THREE.BufferGeometry();
  const names = {in_position: 'POSITION', in_normal: 'NORMAL', in_uv: '_UV', in_tangent: '_TANGENT',
    in_uv_scale: '_UV_SCALE', in_curvature: '_CURVATURE'};
  for (const [name, key] of Object.entries(names)) {
    if (!(key in attr)) throw new Error(`path-detail: ${url}: no ${key} attribute`);
    g.setAttribute(name, accessor(attr[key]));
  }
  g.setAttribute('position', g.attributes.in_position);
  g.setIndex(accessor(prim.indices));
  g.computeBoundingSphere();
  return g;
}
