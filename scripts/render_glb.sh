#!/usr/bin/env bash
# Renders a .glb written by `urbandict export --format glb` to a PNG with three.js (its
# GLTFLoader draws EXT_mesh_gpu_instancing) in headless Chromium, for the docs' pictures.
# Each word's mesh gets one colour, so the instances of a word show alike; a textured roof
# (export --format glb --raster) keeps its texture, the word atlas, and only the walls are coloured.
# Usage: scripts/render_glb.sh city.glb out.png [width height [distance]]
# (distance: the camera's distance as a multiple of the default, which frames most cities)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
glb="$(realpath "$1")"; png="$(realpath -m "$2")"; width="${3:-1200}"; height="${4:-800}"; distance="${5:-1}"
modules="$("$here/tests/export/npm_tools.sh")"
site="$(mktemp -d)"; trap 'kill "$server" 2> /dev/null || true; rm -rf "$site"' EXIT
ln -s "$modules" "$site/node_modules"
ln -s "$glb" "$site/city.glb"
cat > "$site/index.html" <<'HTML'
<!doctype html><html><body style="margin:0;background:#f4f1ec">
<script type="importmap">{"imports":{"three":"./node_modules/three/build/three.module.js",
"three/addons/":"./node_modules/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setSize(innerWidth, innerHeight);
renderer.setClearColor(0xf4f1ec);
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8070, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.0);
sun.position.set(-0.5, 1.0, 0.3);
scene.add(sun);
new GLTFLoader().load('city.glb', (gltf) => {
  // One colour per word (golden-angle hues), so a word's instances show as one colour.
  let word = 0;
  const colours = new Map();
  gltf.scene.traverse((o) => {
    if (!o.isMesh || o.material.map) return;
    if (!colours.has(o.geometry.uuid)) colours.set(o.geometry.uuid, new THREE.Color().setHSL((word++ * 0.618034) % 1, 0.45, 0.62));
    o.material = o.material.clone();
    o.material.color = colours.get(o.geometry.uuid);
  });
  scene.add(gltf.scene);
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3());
  const ground = new THREE.Mesh(new THREE.PlaneGeometry(size.x * 1.3, size.z * 1.3),
                                new THREE.MeshLambertMaterial({ color: 0xe2ddd3 }));
  ground.rotation.x = -Math.PI / 2; ground.position.set(centre.x, -0.05, centre.z);
  scene.add(ground);
  const camera = new THREE.PerspectiveCamera(35, innerWidth / innerHeight, 1, 1e5);
  const reach = Math.max(size.x, size.z) * Number(new URLSearchParams(location.search).get('distance') || 1);
  camera.position.set(centre.x - 0.25 * reach, 0.55 * reach, centre.z + 0.7 * reach);
  camera.lookAt(centre);
  renderer.render(scene, camera);
  document.title = 'rendered';
});
</script></body></html>
HTML
port=$((20000 + RANDOM % 20000))
(cd "$site" && exec /usr/bin/python3 -m http.server "$port" --bind 127.0.0.1 > /dev/null 2>&1) &
server=$!
sleep 1
chromium --headless --no-sandbox --disable-gpu --use-gl=swiftshader --enable-unsafe-swiftshader --hide-scrollbars \
  --window-size="$width,$height" --virtual-time-budget=20000 --screenshot="$png" "http://127.0.0.1:$port/index.html?distance=$distance" > /dev/null 2>&1
echo "$png"
