"""Headless capture speed: frames per second of ``morphplayer render``'s
pipeline, and where the time goes.

    .venv/bin/python benchmarks/bench_render.py [--frames 240] [--sizes 640x360,1280x720]
                                                [--aa auto,msaa] [--instances 100] [--json OUT]

Scenes (the built-in assets/demo.scene.json):
- ``morph``: the player Session's dog -> human morph, timeline times folded
  into the transition window, so every frame evaluates the meta-skeleton and
  draws both meshes dithered (the most expensive part of the demo);
- ``side``: the two walking side by side, solid (outside a transition);
- ``x100``: the morph scene as 100 characters on a grid (100 instances of
  each mesh, one instanced draw per mesh).

Per scene and size:
- ``split``: the stages one after another with ``ctx.finish()`` between
  them, so each is timed alone (ms per frame): evaluate (poses -> skinning
  matrices), upload (joint textures), draw (all passes, GPU finished),
  readback (resolve + read pixels), encode (PNG, level 1, to a file);
- ``e2e``: the real capture loop (asynchronous readback, PNG writing on the
  encoder thread) to a temporary folder, frames per second; ``e2e_noenc``:
  the same without encoding (render + readback only).

Each configuration runs ``--repeat`` times and the best figure is kept, since
other work on a shared machine only ever slows a run down.

Measured (2-core Xeon VM shared with other jobs, llvmpipe / Mesa 22.3.6,
240 frames, best of 3; split in ms per frame; e2e in fps):

    scene  size      aa    e2e PNG  no encode | evaluate upload draw  readback encode
    morph  640x360   fxaa   62.2     88.0     |   0.30    0.12   7.11   3.85    4.12
    morph  640x360   msaa   55.5     72.8     |   0.32    0.13  11.97   1.67    4.05
    morph  1280x720  fxaa   20.5     28.8     |   0.47    0.20  18.71  14.48   12.46
    morph  1280x720  msaa   18.0     22.7     |   0.46    0.19  28.00   7.83   12.33
    side   640x360   fxaa   62.7     91.8     |   1.19    0.10   6.82   4.11    5.11
    side   640x360   msaa   54.1     70.1     |   1.26    0.11  12.01   2.09    5.29
    side   1280x720  fxaa   17.8     26.8     |   1.43    0.15  18.01  14.77   15.10
    side   1280x720  msaa   16.0     25.6     |   1.59    0.15  32.17  10.38   14.86
    x100   640x360   fxaa    5.8      6.0     |   1.96    0.39 161.42   6.31   12.59
    x100   640x360   msaa    3.6      4.0     |   1.98    0.43 242.23   3.43   11.35

(x100 from a run with the stand-in morph, the same GPU work, at a quieter
moment; it draws 1.3 M triangles a frame, and llvmpipe transforms vertices
on the calling thread.  Run-to-run spread on this shared machine is about
+-25 %; under a load average of 4-5 x100 fell to 3.1 / 2.5 fps.)
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks.common import machine  # noqa: E402
from morphplayer.render import RenderTarget, Renderer  # noqa: E402
from morphplayer.render.capture import capture, chunked  # noqa: E402
from morphplayer.render.context import create_headless_context, describe  # noqa: E402
from morphplayer.render.encode import EncoderThread, PngSequence  # noqa: E402
from morphplayer.player.clip_session import ClipSession, load_clip_scene  # noqa: E402
from morphplayer.render.scene import bind_handles, clip_frames, place_characters, scene_camera  # noqa: E402
from morphplayer.resources import assets_dir  # noqa: E402


def _instanced(frames, instances: int, spacing: float):
    """Each frame's characters as ``instances`` copies on a square grid."""
    n = int(round(np.sqrt(instances)))
    grid = np.array([[(i % n - (n - 1) / 2) * spacing, 0.0, (i // n - (n - 1) / 2) * spacing]
                     for i in range(instances)])
    out = []
    for f in frames:
        chars = []
        for c in f.characters:
            skin = np.repeat(np.asarray(c.skin)[None], instances, 0).copy()
            skin[:, :, :3, 3] += grid[:, None, :]
            chars.append(replace(c, skin=skin, visibility=np.full(instances, float(c.visibility))))
        out.append(replace(f, characters=chars))
    return out


def frame_source(kind: str, scene, session, handles, instances: int):
    """``times -> [Frame]`` for a bench scene (see the module docstring)."""
    if kind == "side":
        return lambda times: [bind_handles(f, handles) for f in clip_frames(scene, times)]
    from morphplayer.render.session_frames import measure_session, session_frame
    ground, scale = measure_session(session)
    start, end = session.window

    def fn(times):
        # Times folded into the morph window: both meshes are drawn, dithered.
        tt = start + 0.02 + np.mod(np.atleast_1d(times), end - start - 0.04)
        frames = [bind_handles(session_frame(session, t, None, ground, scale), handles) for t in tt]
        return frames if instances == 1 else _instanced(frames, instances, 1.6 * scale)
    return fn


def bench(ctx, kind: str, size, aa: str, frames: int, instances: int = 1) -> dict:
    path = assets_dir() / "demo.scene.json"
    scene = ClipSession(load_clip_scene(path, place_characters), place_characters)
    session = None
    if kind != "side":
        from morphplayer.player.scene import load_session
        session = load_session(path)
    renderer = Renderer(ctx)
    target = RenderTarget(ctx, size, 4, aa)
    meshes = {c.key: c.mesh for c in scene.characters} if session is None else \
        dict(zip("ab", (c.mesh for c in session.characters)))
    handles = {k: renderer.add_character(m) for k, m in meshes.items()}
    fn = frame_source(kind, scene, session, handles, instances)
    if session is None:
        rig = scene_camera(scene, target.aspect)
    else:
        from morphplayer.render.session_frames import session_frame
        rig = scene_camera(scene, target.aspect,
                           [session_frame(session, t) for t in np.linspace(0, session.duration, 13)])
    if instances > 1:
        from morphplayer.render.camera import Camera, FollowCamera
        n = int(round(np.sqrt(instances)))
        half = 0.5 * n * 1.6 * scene.scale
        cam = Camera.framing(np.array([-half, 0, -half]), np.array([half, 1.8, half]), target.aspect,
                             pitch_deg=30.0)
        rig = FollowCamera(cam, axes="")
    times = np.arange(frames) / 30.0
    res = {"scene": kind, "size": f"{size[0]}x{size[1]}", "aa": target.aa, "frames": frames,
           "instances": instances}
    try:
        # ---- split: each stage alone
        for f in fn(times[:5]):                       # warm up (shader compile, allocation)
            renderer.draw(f, rig.at(f.follow), target)
            target.resolve().read(components=3)
        st = dict(evaluate=0.0, upload=0.0, draw=0.0, readback=0.0, encode=0.0)
        n_split = min(frames, 120)
        with tempfile.TemporaryDirectory() as tmp:
            sink = PngSequence(tmp)
            for k in range(n_split):
                t0 = time.perf_counter()
                f = fn(times[k:k + 1])[0]             # a Session evaluates one frame at a time
                t1 = time.perf_counter()
                up = renderer.upload(f)
                ctx.finish()
                t2 = time.perf_counter()
                renderer.draw(f, rig.at(f.follow), target, uploaded=up)
                ctx.finish()
                t3 = time.perf_counter()
                data = target.resolve().read(components=3, alignment=1)
                t4 = time.perf_counter()
                img = np.frombuffer(data, np.uint8).reshape(size[1], size[0], 3)[::-1]
                sink.write(k, np.ascontiguousarray(img))
                t5 = time.perf_counter()
                for key, dt in zip(st, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
                    st[key] += dt
        res["split_ms"] = {k: round(1000 * v / n_split, 3) for k, v in st.items()}
        res["split_fps"] = round(n_split / sum(st.values()), 1)

        # ---- end to end, the capture loop as `morphplayer render` runs it
        for enc in (False, True):
            with tempfile.TemporaryDirectory() as tmp:
                class Null:
                    def put(self, i, d):
                        pass
                encoder = EncoderThread([PngSequence(tmp)], size) if enc else Null()
                t0 = time.perf_counter()
                capture(renderer, chunked(fn, times), rig.at and (lambda f: rig.at(f.follow)),
                             target, encoder, frames)
                if enc:
                    encoder.close()
                wall = time.perf_counter() - t0
            res["e2e_fps" if enc else "e2e_noenc_fps"] = round(frames / wall, 1)
            if enc:
                res["e2e_encode_thread_ms"] = round(1000 * encoder.seconds / frames, 2)
    finally:
        target.release()
        renderer.release()
    return res


def best_of(runs: list) -> dict:
    """Best figure of each kind over repeated runs: highest fps, lowest ms."""
    r = dict(runs[0])
    for k, v in r.items():
        if k.endswith("_fps"):
            r[k] = max(x[k] for x in runs)
        elif k.endswith("_ms") and isinstance(v, dict):
            r[k] = {s: min(x[k][s] for x in runs) for s in v}
        elif k.endswith("_ms"):
            r[k] = min(x[k] for x in runs)
    r["runs"] = len(runs)
    return r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=240)
    ap.add_argument("--sizes", default="640x360,1280x720")
    ap.add_argument("--aa", default="auto,msaa", help="comma list of auto, msaa, fxaa, none")
    ap.add_argument("--instances", type=int, default=100)
    ap.add_argument("--scenes", default="morph,side,x100")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs per configuration; the best of each figure is kept (the machine is shared)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    ctx = create_headless_context()
    print(f"# {machine()}\n# GL: {describe(ctx)}")
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    rows = []
    for kind in args.scenes.split(","):
        for size in sizes if kind != "x100" else sizes[:1]:
            for aa in args.aa.split(","):
                runs = [bench(ctx, kind, size, aa, args.frames, args.instances if kind == "x100" else 1)
                        for _ in range(max(1, args.repeat))]
                r = best_of(runs)
                rows.append(r)
                s = r["split_ms"]
                print(f"{kind:6s} {r['size']:>9s} {r['aa']:5s}  e2e {r['e2e_fps']:6.1f} fps (PNG)  "
                      f"{r['e2e_noenc_fps']:6.1f} fps (no encode) | split ms: eval {s['evaluate']:.2f} "
                      f"upload {s['upload']:.2f} draw {s['draw']:.2f} readback {s['readback']:.2f} "
                      f"encode {s['encode']:.2f}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "gl": describe(ctx), "rows": rows}, indent=1))
    ctx.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
