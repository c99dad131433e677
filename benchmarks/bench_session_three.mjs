// three.js AnimationMixer crossfade of two clips on a 31-joint skeleton, per
// frame: mixer.update(dt) + updateMatrixWorld, for N skeletons at once (each
// its own bones, mixer and clock).  Run by bench_session.py as
//   node bench_session_three.mjs JOB.json
// from a folder where `three` is installed (never inside the repository).
// JOB.json: {"clip_a": bvh path, "clip_b": bvh path, "counts": [1, 100, 1000],
// "frames": n, "dt": seconds}.  Prints one JSON line per count:
// {"n", "frames", "median_ms", "p99_ms"} (per frame, the whole crowd).
import fs from 'node:fs';
import * as THREE from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import * as SkeletonUtils from 'three/examples/jsm/utils/SkeletonUtils.js';

const job = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const loader = new BVHLoader();
const a = loader.parse(fs.readFileSync(job.clip_a, 'utf8'));
const b = loader.parse(fs.readFileSync(job.clip_b, 'utf8'));

function figure(k) {
  const root = SkeletonUtils.clone(a.skeleton.bones[0]);
  const holder = new THREE.Object3D();
  holder.add(root);
  const mixer = new THREE.AnimationMixer(holder);
  const A = mixer.clipAction(a.clip), B = mixer.clipAction(b.clip);
  A.play(); B.play();
  // a crossfade that stays in progress for the whole run: both clips sampled and blended
  A.crossFadeTo(B, 1e6, false);
  mixer.update(0.013 * k);  // independent clocks
  return { holder, mixer };
}

function quantile(v, q) {
  const s = [...v].sort((x, y) => x - y);
  return s[Math.min(s.length - 1, Math.floor(q * s.length))];
}

for (const n of job.counts) {
  const figs = Array.from({ length: n }, (_, k) => figure(k));
  const frames = Math.max(20, Math.round(job.frames / Math.max(1, n / 20)));
  const times = [];
  for (let f = 0; f < frames + 10; f++) {
    const t0 = process.hrtime.bigint();
    for (const g of figs) { g.mixer.update(job.dt); g.holder.updateMatrixWorld(true); }
    const dt = Number(process.hrtime.bigint() - t0) * 1e-6;
    if (f >= 10) times.push(dt);  // after JIT warm-up
  }
  const bones = figs[0].holder.children[0];
  let joints = 0; bones.traverse((o) => { if (o.isBone && o.name !== 'ENDSITE') joints++; });
  console.log(JSON.stringify({ n, joints, frames, median_ms: quantile(times, 0.5), p99_ms: quantile(times, 0.99) }));
}
