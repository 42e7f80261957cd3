// Loads a crowd .glb with three.js's GLTFLoader, plays its animation to a time and prints, as
// JSON, what three.js made of it and where it puts a few vertices of the first body (skinned)
// and of the first garment (morphed), in world space.
// Usage: node .ci/load-three.mjs FILE.glb TIME_S VERTICES
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
const require = createRequire(import.meta.url);
const THREE = require("three");
const { GLTFLoader } = await import("three/examples/jsm/loaders/GLTFLoader.js");

const [file, time, count] = [process.argv[2], Number(process.argv[3]), Number(process.argv[4])];
const buf = readFileSync(file);
const ab = buf.buffer.slice(buf.byteOffset, buf.byteOffset + buf.byteLength);
new GLTFLoader().parse(ab, "", (gltf) => {
  const meshes = [];
  gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
  const clip = gltf.animations[0];
  const mixer = new THREE.AnimationMixer(gltf.scene);
  mixer.clipAction(clip).play();
  mixer.setTime(time);
  gltf.scene.updateMatrixWorld(true);
  const skinned = meshes.filter((m) => m.isSkinnedMesh);
  const morphed = meshes.filter((m) => m.morphTargetInfluences);
  const at = (mesh, i) => {
    const v = new THREE.Vector3();
    mesh.getVertexPosition(i, v); // morph targets, and bones for a skinned mesh
    return v.applyMatrix4(mesh.matrixWorld).toArray();
  };
  // At most `count` vertices of each mesh (fewer if it has fewer).
  const range = (mesh) =>
    Array.from({ length: Math.min(count, mesh.geometry.attributes.position.count) }, (_, i) => i);
  console.log(JSON.stringify({
    meshes: meshes.length,
    skinned: skinned.length,
    morphed: morphed.length,
    duration: clip.duration,
    body: range(skinned[0]).map((i) => at(skinned[0], i)),
    garment: range(morphed[0]).map((i) => at(morphed[0], i)),
  }));
}, (e) => { console.error("three.js could not load the file:", e); process.exit(1); });
