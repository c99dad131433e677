// three.js SkeletonUtils.retargetClip on the same clip and skeletons as
// bench_retarget.py, for the throughput ratio.  Run by bench_retarget.py as
//   node bench_retarget_three.mjs JOB.json
// from a folder where `three` is installed (never inside the repository).
// JOB.json: {"source_bvh": path, "targets": [{"label", "names", "parents",
// "offsets", "rest_rot" (wxyz), "map": {targetName: sourceName}, "hip"}],
// "repeats": n, "cpu": bool}.  Prints one JSON line per target: {"label", "frames",
// "seconds"} (best wall time), with "cpu_seconds" (best process CPU time) when "cpu".
import fs from 'node:fs';
import * as THREE from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import * as SkeletonUtils from 'three/examples/jsm/utils/SkeletonUtils.js';

const job = JSON.parse(fs.readFileSync(process.argv[2], 'utf8'));
const src = new BVHLoader().parse(fs.readFileSync(job.source_bvh, 'utf8'));
const srcHelper = new THREE.SkeletonHelper(src.skeleton.bones[0]);
srcHelper.skeleton = src.skeleton;

function buildTarget(t) {
  const bones = t.names.map((n, i) => {
    const b = new THREE.Bone();
    b.name = n;
    b.position.fromArray(t.offsets[i]);
    const q = t.rest_rot[i];
    b.quaternion.set(q[1], q[2], q[3], q[0]);
    return b;
  });
  t.parents.forEach((p, i) => { if (p >= 0) bones[p].add(bones[i]); });
  const holder = new THREE.Object3D();
  holder.add(bones[0]);
  holder.updateMatrixWorld(true);
  const skeleton = new THREE.Skeleton(bones);
  holder.skeleton = skeleton;
  return holder;
}

for (const t of job.targets) {
  const target = buildTarget(t);
  const opts = () => ({ names: t.map, hip: t.hip, fps: 1 / src.clip.tracks[0].times[1] });
  SkeletonUtils.retargetClip(target, srcHelper, src.clip, opts());  // warm-up (JIT)
  let best = Infinity, bestCpu = Infinity, frames = 0;
  for (let r = 0; r < job.repeats; r++) {
    const c0 = process.cpuUsage();
    const t0 = process.hrtime.bigint();
    const clip = SkeletonUtils.retargetClip(target, srcHelper, src.clip, opts());
    const dt = Number(process.hrtime.bigint() - t0) * 1e-9;
    const c = process.cpuUsage(c0);  // the process's user + system CPU time (us) of the call
    frames = clip.tracks[0].times.length;
    best = Math.min(best, dt);
    bestCpu = Math.min(bestCpu, (c.user + c.system) * 1e-6);
  }
  const out = { label: t.label, frames, seconds: best };
  if (job.cpu) out.cpu_seconds = bestCpu;
  console.log(JSON.stringify(out));
}
