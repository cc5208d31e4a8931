"""A dual-FR3 or dual-Panda run in Foxglove's 3-D panel: live over the Foxglove WebSocket, or into an MCAP file.

    dualarm-vdc live [RUN] [--algorithm N] [--port 8765] [--speed 1] [--fps 30] [--loop]
    dualarm-vdc live [RUN] --mcap F.mcap [--fps 30]          # the same scene into a file, no server

RUN is what `dualarm-vdc replay` takes (a `make franka` output directory, or a dual-Panda run). The scene is
built from the replay's MuJoCo model of the run's scenario, posed from the truth as the replay poses it; it
is drawn with the geometry the physics uses (the collision meshes, as the Panda replay draws them: the FR3's
visual meshes have hundreds of thousands of triangles). In Foxglove (foxglove-sdk, https://foxglove.dev), open a
connection to ws://127.0.0.1:PORT, or open the MCAP file, and add a 3-D panel (display frame `world`):

- `/scene` (foxglove.SceneUpdate): one entity per body, its geoms in the body's own frame, sent once to a
  file and again every second to the server (a panel that joins late gets it);
- `/tf` (foxglove.FrameTransforms): each body's pose in `world` at every frame;
- `/force` (foxglove.SceneUpdate): the table's force on the box as a red arrow up from the front edge of the
  box's bottom face, 2 cm per N, as in the replay;
- `/contact_force` (JSON): the run's time [s] and the contact force [N], for a plot panel.

Frames are taken every 1/fps seconds of the run's time. The server listens on 127.0.0.1 only; it sends the
frames at --speed times the run's time, and with --loop starts again at the end until interrupted.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

from ..core import paths
from ..model import scenario
from . import replay

MESH, BOX, SPHERE, CYLINDER, PLANE = 7, 6, 2, 5, 0      # mujoco.mjtGeom
CONTACT_SCHEMA = {"title": "dualarm.contact_force", "type": "object",
                  "properties": {"t": {"type": "number", "description": "the run's time [s]"},
                                 "f_contact": {"type": "number", "description": "the contact force [N]"}},
                  "required": ["t", "f_contact"]}


def _drawn(m) -> list[int]:
    """The geoms drawn: boxes, spheres, cylinders and meshes of group 0 (the scene's own) and of group 3 (the
    arms' collision geometry, where the model has it apart from its visual meshes); no planes (Foxglove draws
    its own grid)."""
    return [g for g in range(m.ngeom) if int(m.geom_type[g]) in (MESH, BOX, SPHERE, CYLINDER)
            and int(m.geom_group[g]) in (0, 3)]


def _quat(wxyz):
    from foxglove.messages import Quaternion
    return Quaternion(x=float(wxyz[1]), y=float(wxyz[2]), z=float(wxyz[3]), w=float(wxyz[0]))


def _pose(pos, wxyz):
    from foxglove.messages import Pose, Vector3
    return Pose(position=Vector3(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])), orientation=_quat(wxyz))


class Scene:
    """The run's scene for Foxglove, from a replay model (replay.Renderer or PandaRenderer, posed, not drawn)."""

    def __init__(self, view):
        self.view = view
        m = view.model
        self.geoms = _drawn(m)
        self.bodies = sorted({int(m.geom_bodyid[g]) for g in self.geoms if int(m.geom_bodyid[g]) != 0})
        self.names = {b: (m.body(b).name or f"body{b}") for b in self.bodies}
        self.names[0] = "world"

    def _color(self, g):
        from foxglove.messages import Color
        m = self.view.model
        name = m.body(int(m.geom_bodyid[g])).name
        if name == "box":
            r, gr, b = replay.BOX_RGB
            return Color(r=r, g=gr, b=b, a=1.0)
        if int(m.geom_type[g]) == MESH:
            return Color(r=0.92, g=0.92, b=0.92, a=1.0)          # the Panda replay's grey
        c = m.geom_rgba[g]
        return Color(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))

    def entities(self, t_ns: int):
        """The foxglove.SceneUpdate of every body's geometry, each in its body's frame."""
        from foxglove.messages import (CubePrimitive, CylinderPrimitive, Point3, SceneEntity, SceneUpdate,
                                       SpherePrimitive, Timestamp, TriangleListPrimitive, Vector3)
        m = self.view.model
        per = {b: {"cubes": [], "spheres": [], "cylinders": [], "triangles": []} for b in [0] + self.bodies}
        for g in self.geoms:
            b, ty, sz = int(m.geom_bodyid[g]), int(m.geom_type[g]), m.geom_size[g]
            pose, color = _pose(m.geom_pos[g], m.geom_quat[g]), self._color(g)
            if ty == BOX:
                per[b]["cubes"].append(CubePrimitive(pose=pose, color=color, size=Vector3(
                    x=2 * float(sz[0]), y=2 * float(sz[1]), z=2 * float(sz[2]))))
            elif ty == SPHERE:
                d = 2 * float(sz[0])
                per[b]["spheres"].append(SpherePrimitive(pose=pose, color=color, size=Vector3(x=d, y=d, z=d)))
            elif ty == CYLINDER:
                d = 2 * float(sz[0])
                per[b]["cylinders"].append(CylinderPrimitive(pose=pose, color=color, bottom_scale=1.0, top_scale=1.0,
                                                             size=Vector3(x=d, y=d, z=2 * float(sz[1]))))
            else:
                k = int(m.geom_dataid[g])
                va, vn = int(m.mesh_vertadr[k]), int(m.mesh_vertnum[k])
                fa, fn = int(m.mesh_faceadr[k]), int(m.mesh_facenum[k])
                pts = [Point3(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in m.mesh_vert[va:va + vn]]
                idx = m.mesh_face[fa:fa + fn].reshape(-1).astype(int).tolist()
                per[b]["triangles"].append(TriangleListPrimitive(pose=pose, color=color, points=pts, indices=idx))
        ts = Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        return SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id=self.names[b], id=f"body/{self.names[b]}",
                                                 frame_locked=True, **prims) for b, prims in per.items()
                                     if any(prims.values())])

    def transforms(self, t_ns: int, q, box_p, box_R):
        """The foxglove.FrameTransforms of every drawn body in `world`, the arms at q and the box at (box_p, box_R)."""
        from foxglove.messages import FrameTransform, FrameTransforms, Timestamp, Vector3
        self.view.pose(np.asarray(q, float), np.asarray(box_p, float), np.asarray(box_R, float))
        d = self.view.data
        ts = Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        return FrameTransforms(transforms=[
            FrameTransform(timestamp=ts, parent_frame_id="world", child_frame_id=self.names[b],
                           translation=Vector3(x=float(d.xpos[b][0]), y=float(d.xpos[b][1]), z=float(d.xpos[b][2])),
                           rotation=_quat(d.xquat[b])) for b in self.bodies])

    def force(self, t_ns: int, f_contact: float, box_p, box_R):
        """The foxglove.SceneUpdate of the contact force's arrow (none without a force)."""
        from foxglove.messages import ArrowPrimitive, Color, SceneEntity, SceneUpdate, Timestamp
        ts = Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        arrows = []
        if f_contact > 0.0:
            a = np.asarray(box_p) + np.asarray(box_R) @ np.array([0.0, self.view.half_w + 0.03, -self.view.half_h])
            L = f_contact * replay.ARROW_M_PER_N
            head = min(0.03, L)
            up = (np.sqrt(0.5), 0.0, -np.sqrt(0.5), 0.0)          # w, x, y, z: the arrow's +x turned to +z
            arrows.append(ArrowPrimitive(pose=_pose(a, up), shaft_length=L - head, shaft_diameter=0.012,
                                         head_length=head, head_diameter=0.03, color=Color(r=0.9, g=0.1, b=0.1, a=1.0)))
        return SceneUpdate(entities=[SceneEntity(timestamp=ts, frame_id="world", id="contact_force", arrows=arrows)])


class Publisher:
    """The scene's channels, logged to whatever sinks the SDK's context has (a server, an MCAP file)."""

    def __init__(self, context=None):
        import foxglove
        from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel
        self.scene = SceneUpdateChannel("/scene", context=context)
        self.tf = FrameTransformsChannel("/tf", context=context)
        self.force = SceneUpdateChannel("/force", context=context)
        self.contact = foxglove.Channel("/contact_force", schema=CONTACT_SCHEMA, message_encoding="json",
                                        context=context)

    def frame(self, s: Scene, truth: dict, i: int, t_ns: int | None, log_ns: int | None = None) -> None:
        """Frame i of the truth; t_ns: its time in the messages (the run's), log_ns: its log time (None: now)."""
        box_p, box_R, f = truth["box_p"][i], truth["box_R"][i], float(truth["f_contact"][i])
        self.tf.log(s.transforms(t_ns, truth["q"][i], box_p, box_R), log_time=log_ns)
        self.force.log(s.force(t_ns, f, box_p, box_R), log_time=log_ns)
        self.contact.log({"t": float(truth["t"][i]), "f_contact": f}, log_time=log_ns)


def frame_indices(truth: dict, fps: float, t0: float = 0.0, t1: float | None = None) -> list[int]:
    """The truth's step nearest to each 1/fps of its time from t0 to t1 (none when t0 lies beyond the truth)."""
    last = float(truth["t"][-1])
    t_end = min(last, t1) if t1 is not None else last
    return [i for i, _ in replay.frames(truth, np.arange(t0, t_end + 1e-9, 1.0 / fps))] if t0 <= last else []


def write_mcap(path: pathlib.Path, s: Scene, truth: dict, idx: list[int]) -> int:
    """The scene into an MCAP file, at the run's times: the bodies once, then every frame. Frames written."""
    import foxglove
    ctx = foxglove.Context()
    w = foxglove.open_mcap(str(path), allow_overwrite=True, context=ctx)
    try:
        pub = Publisher(ctx)
        t0 = int(round(float(truth["t"][idx[0]]) * 1e9)) if idx else 0
        pub.scene.log(s.entities(t0), log_time=t0)
        for i in idx:
            t = int(round(float(truth["t"][i]) * 1e9))
            pub.frame(s, truth, i, t, t)
    finally:
        w.close()
    return len(idx)


def serve(s: Scene, truth: dict, idx: list[int], port: int, speed: float, loop: bool, ready=None,
          stop=None) -> int:
    """The scene to Foxglove over its WebSocket on 127.0.0.1:port, every frame at its time / speed; the bodies
    again every second. ready(server) is called once it listens; stop() ends it when true. Frames sent."""
    import foxglove
    if not idx:
        raise ValueError("no frame to serve")
    ctx = foxglove.Context()
    server = foxglove.start_server(name="dualarm-vdc", host="127.0.0.1", port=port, context=ctx)
    sent = 0
    try:
        pub = Publisher(ctx)
        if ready is not None:
            ready(server)
        while True:
            start, last_scene = time.monotonic(), -1.0
            t_first = float(truth["t"][idx[0]]) if idx else 0.0
            for i in idx:
                run_t = float(truth["t"][i])
                due = start + (run_t - t_first) / speed
                while (now := time.monotonic()) < due:
                    time.sleep(min(0.01, due - now))
                if now - last_scene >= 1.0:
                    pub.scene.log(s.entities(int(run_t * 1e9)))
                    last_scene = now
                pub.frame(s, truth, i, int(round(run_t * 1e9)))
                sent += 1
                if stop is not None and stop():
                    return sent
            if not loop:
                return sent
    finally:
        server.stop()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="dualarm-vdc live", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n\n".join(__doc__.split("\n\n")[2:]))
    ap.add_argument("run", nargs="?", type=pathlib.Path, default=paths.RUNS / "dual_fr3",
                    help="a `make franka` output directory or a dual-Panda run (default runs/dual_fr3)")
    ap.add_argument("--algorithm", type=int, default=1, help="which algorithm's truth or record")
    ap.add_argument("--mcap", type=pathlib.Path, default=None, help="write the scene into this MCAP file "
                    "instead of serving it")
    ap.add_argument("--port", type=int, default=8765, help="the WebSocket's port on 127.0.0.1 (0: any free one)")
    ap.add_argument("--fps", type=float, default=30.0, help="frames per second of the run's time")
    ap.add_argument("--speed", type=float, default=1.0, help="the server's playback speed (1: the run's time)")
    ap.add_argument("--loop", action="store_true", help="the server starts again at the end, until interrupted")
    ap.add_argument("--from", dest="t0", type=float, default=0.0, help="start [s of the run's time]")
    ap.add_argument("--to", dest="t1", type=float, default=None, help="end [s] (default: the truth's end)")
    ap.add_argument("--scenario", default=None, help="the run's scenario (default: what the run names)")
    scenario.add_set_option(ap)
    a = ap.parse_args(argv)
    if a.fps <= 0 or a.speed <= 0:
        print("error: --fps and --speed are positive", file=sys.stderr)
        return 2
    try:
        truth, sc, panda, truth_path = replay.load_run(a.run, a.algorithm, a.scenario, a.sets)
    except replay.RunError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    view = replay.PandaRenderer(sc, render=False) if panda else replay.Renderer(sc, render=False)
    s = Scene(view)
    idx = frame_indices(truth, a.fps, a.t0, a.t1)
    if not idx:
        print(f"error: no frame from {a.t0:g} s to {a.t1 if a.t1 is not None else float(truth['t'][-1]):g} s",
              file=sys.stderr)
        return 2
    if a.mcap is not None:
        a.mcap.parent.mkdir(parents=True, exist_ok=True)
        n = write_mcap(a.mcap, s, truth, idx)
        print(f"wrote {a.mcap}: {n} frames of {len(s.bodies)} bodies from {truth_path}")
        return 0

    def ready(server):
        print(f"serving {truth_path} on ws://127.0.0.1:{server.port} ({len(idx)} frames at {a.speed:g}x); "
              "in Foxglove: Open connection, then a 3-D panel", flush=True)
    try:
        n = serve(s, truth, idx, a.port, a.speed, a.loop, ready)
    except KeyboardInterrupt:
        return 0
    print(f"sent {n} frames")
    return 0


if __name__ == "__main__":
    sys.exit(main())
