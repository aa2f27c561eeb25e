// Reads a .glb with two real readers: the Khronos glTF-Validator (zero errors wanted) and
// three.js's GLTFLoader, which draws EXT_mesh_gpu_instancing as InstancedMesh. Prints JSON:
// the validator's counts, and per instance (node extras: word_id, structure_ids; or, in a
// file without instancing, one plain mesh per node with extras word_id, structure_id) the
// world positions of its mesh's ground vertices and the facing of its roof and floor
// triangles as three.js renders them (front face flipped when the world matrix's determinant
// is negative); and the file's extensionsUsed and counts of meshes and of nodes with a mesh.
// A textured file (export --raster): its counts of images and textures, of primitives whose
// material has a baseColorTexture and of those with TEXCOORD_0, the range of all UVs, and per
// word the box (u0, v0, u1, v1) of its roofs' UVs. A textured word's roof primitive is not
// another instance: its instances are listed from its walls' primitive.
// Usage: node check_glb.mjs file.glb   (NODE_PATH: a node_modules with gltf-validator, three)
import fs from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';

// GLTFLoader reaches an embedded image through self.URL; Node has no image decoder, so the
// texture itself loads as null (GLTFLoader logs it): the checks read the UVs, not the pixels.
globalThis.self ??= globalThis;
const require = createRequire(import.meta.url);
const modules = process.env.NODE_PATH.split(':')[0];
const validator = require(path.join(modules, 'gltf-validator'));
const THREE = await import(path.join(modules, 'three/build/three.module.js'));
const { GLTFLoader } = await import(path.join(modules, 'three/examples/jsm/loaders/GLTFLoader.js'));

const bytes = fs.readFileSync(process.argv[2]);
const report = await validator.validateBytes(new Uint8Array(bytes));
const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(buffer, '', resolve, reject));
gltf.scene.updateMatrixWorld(true);

const instances = [];
const uvBoxes = {};
let uvMin = Infinity, uvMax = -Infinity;
let roofsUp = 0, roofsDown = 0, floorsDown = 0, floorsUp = 0;
gltf.scene.traverse((object) => {
  if (!object.isMesh) return;
  const own = (data) => data.structure_ids || data.structure_id !== undefined;
  const extras = own(object.userData) ? object.userData : object.parent.userData;
  const ids = extras.structure_ids || [extras.structure_id];
  const count = object.isInstancedMesh ? object.count : 1;
  const position = object.geometry.getAttribute('position');
  const index = object.geometry.getIndex();
  const height = extras.height_m;
  const uv = object.geometry.getAttribute('uv');
  if (uv) {
    const box = uvBoxes[extras.word_id] || [Infinity, Infinity, -Infinity, -Infinity];
    for (let v = 0; v < uv.count; ++v) {
      const [s, t] = [uv.getX(v), uv.getY(v)];
      box[0] = Math.min(box[0], s); box[1] = Math.min(box[1], t); box[2] = Math.max(box[2], s); box[3] = Math.max(box[3], t);
      uvMin = Math.min(uvMin, s, t); uvMax = Math.max(uvMax, s, t);
    }
    uvBoxes[extras.word_id] = box;
  }
  const instanceMatrix = new THREE.Matrix4();
  const world = new THREE.Matrix4();
  const p = new THREE.Vector3();
  for (let i = 0; i < count; ++i) {
    if (object.isInstancedMesh) object.getMatrixAt(i, instanceMatrix);
    world.multiplyMatrices(object.matrixWorld, instanceMatrix);
    const facing = Math.sign(world.determinant());
    const ground = [];
    for (let v = 0; v < position.count; ++v) {
      if (Math.abs(position.getY(v)) > 1e-6) continue;
      p.fromBufferAttribute(position, v).applyMatrix4(world);
      ground.push([p.x, p.z]);
    }
    for (let t = 0; t < index.count; t += 3) {
      const [a, b, c] = [0, 1, 2].map((k) => new THREE.Vector3().fromBufferAttribute(position, index.getX(t + k)));
      const y = a.y;
      if (Math.abs(b.y - y) > 1e-6 || Math.abs(c.y - y) > 1e-6) continue;  // a wall
      [a, b, c].forEach((q) => q.applyMatrix4(world));
      const up = new THREE.Vector3().subVectors(b, a).cross(new THREE.Vector3().subVectors(c, a)).y * facing;
      if (Math.abs(y - height) < 1e-4) { if (up > 0) ++roofsUp; else ++roofsDown; }
      else if (Math.abs(y) < 1e-6) { if (up < 0) ++floorsDown; else ++floorsUp; }
    }
    if (!uv) instances.push({ structure_id: ids[i], word_id: extras.word_id, instanced: object.isInstancedMesh === true, ground });
  }
});
const json = gltf.parser.json;
const texturedPrimitives = [];
for (const mesh of json.meshes)
  for (const primitive of mesh.primitives)
    if (json.materials[primitive.material]?.pbrMetallicRoughness?.baseColorTexture) texturedPrimitives.push(primitive);
const texture = {
  images: (json.images || []).length, textures: (json.textures || []).length,
  imageMimeTypes: (json.images || []).map((i) => i.mimeType),
  texturedPrimitives: texturedPrimitives.length,
  withTexcoord: texturedPrimitives.filter((p) => p.attributes.TEXCOORD_0 !== undefined).length,
  uvMin: Number.isFinite(uvMin) ? uvMin : null, uvMax: Number.isFinite(uvMax) ? uvMax : null, uvBoxes,
};
console.log(JSON.stringify({
  texture,
  errors: report.issues.numErrors, warnings: report.issues.numWarnings,
  messages: report.issues.messages.filter((m) => m.severity <= 1),
  extras: gltf.parser.json.asset.extras, instances,
  extensionsUsed: gltf.parser.json.extensionsUsed || [], meshes: gltf.parser.json.meshes.length,
  meshNodes: gltf.parser.json.nodes.filter((n) => n.mesh !== undefined).length, roofsUp, roofsDown, floorsDown, floorsUp,
}));
